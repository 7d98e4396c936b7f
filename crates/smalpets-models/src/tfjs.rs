//! TensorFlow.js graph models (a `model.json` topology and its weights file) translated
//! into an ONNX graph in memory, so that tract runs them like the ONNX models: tract reads
//! no TensorFlow format, and the detector's weights ship only as a TF.js graph (npm).
//!
//! Only the operations of the graphs smalpets ships are translated; any other names
//! itself in the error. TensorFlow's NHWC convolutions, pools and resizes are wrapped in
//! transposes to ONNX's NCHW (tract's optimiser folds the pairs away), integer shape
//! arithmetic on constants is folded here, and float16-quantised weights are widened to
//! f32 as TF.js does when it loads them.

use std::collections::HashMap;

use serde::Deserialize;
use serde_json::Value;
use tract_onnx::pb;
use tract_onnx::prelude::f16;

/// Why a TF.js graph could not be translated.
#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    #[error("the topology is not TF.js graph-model JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("the weights file holds {have} bytes, the manifest needs {need}")]
    WeightsSize { have: usize, need: usize },
    #[error("weight {name} has the unsupported type {dtype}")]
    WeightType { name: String, dtype: String },
    #[error("node {node} ({op}) is not supported by smalpets' TF.js translation")]
    Unsupported { node: String, op: String },
    #[error("node {node} needs a constant {what}")]
    NotConstant { node: String, what: &'static str },
    #[error("node {node} names the missing input {input}")]
    MissingInput { node: String, input: String },
}

#[derive(Deserialize)]
struct GraphModel {
    #[serde(rename = "modelTopology")]
    topology: Topology,
    #[serde(rename = "weightsManifest")]
    manifest: Vec<ManifestGroup>,
    signature: Signature,
}

#[derive(Deserialize)]
struct Topology {
    node: Vec<NodeDef>,
}

#[derive(Deserialize)]
struct NodeDef {
    name: String,
    op: String,
    #[serde(default)]
    input: Vec<String>,
    #[serde(default)]
    attr: HashMap<String, Value>,
}

#[derive(Deserialize)]
struct ManifestGroup {
    weights: Vec<WeightEntry>,
}

#[derive(Deserialize)]
struct WeightEntry {
    name: String,
    shape: Vec<usize>,
    dtype: String,
    quantization: Option<Quantization>,
}

#[derive(Deserialize)]
struct Quantization {
    dtype: String,
}

#[derive(Deserialize)]
struct Signature {
    inputs: HashMap<String, Value>,
    outputs: HashMap<String, Value>,
}

/// A constant known at translation time.
#[derive(Clone, Debug)]
enum Const {
    F32(Vec<usize>, Vec<f32>),
    I64(Vec<usize>, Vec<i64>),
}

impl Const {
    fn shape(&self) -> &[usize] {
        match self {
            Const::F32(s, _) | Const::I64(s, _) => s,
        }
    }

    fn ints(&self) -> Option<&[i64]> {
        match self {
            Const::I64(_, v) => Some(v),
            Const::F32(..) => None,
        }
    }

    fn proto(&self, name: &str) -> pb::TensorProto {
        let (dims, data_type, raw) = match self {
            Const::F32(s, v) => (
                s,
                pb::tensor_proto::DataType::Float,
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ),
            Const::I64(s, v) => (
                s,
                pb::tensor_proto::DataType::Int64,
                v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ),
        };
        pb::TensorProto {
            dims: dims.iter().map(|&d| d as i64).collect(),
            data_type: data_type as i32,
            name: name.to_string(),
            raw_data: raw,
            ..Default::default()
        }
    }
}

/// An ONNX model of a TF.js graph, with the shapes of its outputs in the order of the
/// graph's outputs (the signature's, sorted by name).
pub struct Translated {
    pub model: pb::ModelProto,
    pub output_shapes: Vec<Vec<usize>>,
}

/// Translates the graph model `json` (its text) with the weights file `bin`. The graph
/// must have one input, of a fixed shape.
pub fn translate(json: &str, bin: &[u8]) -> Result<Translated, GraphError> {
    let g: GraphModel = serde_json::from_str(json)?;
    let weights = read_weights(&g.manifest, bin)?;
    let nodes: HashMap<&str, &NodeDef> = g
        .topology
        .node
        .iter()
        .map(|n| (n.name.as_str(), n))
        .collect();
    let placeholders: HashMap<String, Vec<usize>> = g
        .signature
        .inputs
        .iter()
        .map(|(k, v)| {
            let dims = v["tensorShape"]["dim"]
                .as_array()
                .cloned()
                .unwrap_or_default();
            let shape = dims
                .iter()
                .map(|d| d["size"].as_str().and_then(|s| s.parse().ok()).unwrap_or(0))
                .collect();
            (base(k).to_string(), shape)
        })
        .collect();
    let mut outputs: Vec<&String> = g.signature.outputs.keys().collect();
    outputs.sort();
    let mut t = Translator {
        nodes: &nodes,
        weights,
        placeholders,
        consts: HashMap::new(),
        emitted: HashMap::new(),
        onnx: Vec::new(),
        initializers: Vec::new(),
        fresh: 0,
    };
    let mut outs = Vec::new();
    for o in outputs {
        outs.push(t.value(o)?);
    }
    let mut inputs: Vec<(String, Vec<usize>)> = t
        .placeholders
        .iter()
        .map(|(k, s)| (format!("{k}:0"), s.clone()))
        .collect();
    inputs.sort();
    let value_info = |name: &str, shape: &[usize]| pb::ValueInfoProto {
        name: name.to_string(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: pb::tensor_proto::DataType::Float as i32,
                shape: Some(pb::TensorShapeProto {
                    dim: shape
                        .iter()
                        .map(|&d| pb::tensor_shape_proto::Dimension {
                            value: Some(pb::tensor_shape_proto::dimension::Value::DimValue(
                                d as i64,
                            )),
                            ..Default::default()
                        })
                        .collect(),
                }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    };
    let graph = pb::GraphProto {
        node: t.onnx,
        initializer: t.initializers,
        input: inputs.iter().map(|(i, s)| value_info(i, s)).collect(),
        output: outs.iter().map(|o| value_info(&o.name, &o.shape)).collect(),
        name: "tfjs".into(),
        ..Default::default()
    };
    let model = pb::ModelProto {
        ir_version: 8,
        opset_import: vec![pb::OperatorSetIdProto {
            domain: String::new(),
            version: 13,
        }],
        graph: Some(graph),
        ..Default::default()
    };
    Ok(Translated {
        model,
        output_shapes: outs.into_iter().map(|o| o.shape).collect(),
    })
}

/// The manifest's weights read out of `bin`, in order, float16 widened to f32 and int32
/// to i64 (ONNX's shape type).
fn read_weights(
    manifest: &[ManifestGroup],
    bin: &[u8],
) -> Result<HashMap<String, Const>, GraphError> {
    let mut at = 0usize;
    let mut out = HashMap::new();
    let entries = manifest.iter().flat_map(|g| &g.weights);
    let need: usize = entries
        .clone()
        .map(|w| {
            let half = w
                .quantization
                .as_ref()
                .is_some_and(|q| q.dtype == "float16");
            w.shape.iter().product::<usize>() * if half { 2 } else { 4 }
        })
        .sum();
    if bin.len() < need {
        return Err(GraphError::WeightsSize {
            have: bin.len(),
            need,
        });
    }
    for w in entries {
        let n: usize = w.shape.iter().product();
        let quant = w.quantization.as_ref().map(|q| q.dtype.as_str());
        let value = match (w.dtype.as_str(), quant) {
            ("float32", Some("float16")) => {
                let v = bin[at..at + 2 * n]
                    .chunks_exact(2)
                    .map(|b| f16::from_le_bytes([b[0], b[1]]).to_f32())
                    .collect();
                at += 2 * n;
                Const::F32(w.shape.clone(), v)
            }
            ("float32", None) => {
                let v = bin[at..at + 4 * n]
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                    .collect();
                at += 4 * n;
                Const::F32(w.shape.clone(), v)
            }
            ("int32", None) => {
                let v = bin[at..at + 4 * n]
                    .chunks_exact(4)
                    .map(|b| i64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])))
                    .collect();
                at += 4 * n;
                Const::I64(w.shape.clone(), v)
            }
            (d, q) => {
                return Err(GraphError::WeightType {
                    name: w.name.clone(),
                    dtype: q.map_or(d.to_string(), |q| format!("{d} quantised as {q}")),
                });
            }
        };
        out.insert(w.name.clone(), value);
    }
    Ok(out)
}

/// A node name without its output index (`a/b:1` → `a/b`).
fn base(name: &str) -> &str {
    name.split(':').next().unwrap_or(name)
}

/// An input reference's output index (`a/b:1` → 1, `a/b` → 0).
fn index(name: &str) -> usize {
    name.split_once(':')
        .and_then(|(_, i)| i.parse().ok())
        .unwrap_or(0)
}

/// A runtime value of the ONNX graph: its name and its shape (every shape is static: the
/// graphs translated here have fixed input sizes, and ONNX's grouped convolutions need
/// their input's channel count).
#[derive(Clone, Debug)]
struct Val {
    name: String,
    shape: Vec<usize>,
}

struct Translator<'a> {
    nodes: &'a HashMap<&'a str, &'a NodeDef>,
    weights: HashMap<String, Const>,
    /// The graph's inputs and their shapes.
    placeholders: HashMap<String, Vec<usize>>,
    /// Values known at translation time, by reference (`node:index`).
    consts: HashMap<String, Const>,
    /// The translated outputs (ONNX value name and static shape), by reference.
    emitted: HashMap<String, Val>,
    onnx: Vec<pb::NodeProto>,
    initializers: Vec<pb::TensorProto>,
    fresh: usize,
}

/// The NHWC → NCHW and NCHW → NHWC permutations.
const TO_NCHW: [usize; 4] = [0, 3, 1, 2];
const TO_NHWC: [usize; 4] = [0, 2, 3, 1];

impl Translator<'_> {
    /// The ONNX value of the TF reference `r` (translating its node first).
    fn value(&mut self, r: &str) -> Result<Val, GraphError> {
        let key = format!("{}:{}", base(r), index(r));
        if !self.emitted.contains_key(&key) && !self.consts.contains_key(&key) {
            self.node(base(r))?;
        }
        if let Some(v) = self.emitted.get(&key) {
            return Ok(v.clone());
        }
        // A constant used as a runtime value: an initializer.
        let c = self
            .consts
            .get(&key)
            .cloned()
            .ok_or_else(|| GraphError::MissingInput {
                node: base(r).to_string(),
                input: r.to_string(),
            })?;
        let name = format!("{key}/const");
        self.initializers.push(c.proto(&name));
        let v = Val {
            name,
            shape: c.shape().to_vec(),
        };
        self.emitted.insert(key, v.clone());
        Ok(v)
    }

    /// The constant value of the TF reference `r`, if it is one.
    fn constant(&mut self, r: &str) -> Result<Option<Const>, GraphError> {
        let key = format!("{}:{}", base(r), index(r));
        if !self.consts.contains_key(&key) && !self.emitted.contains_key(&key) {
            self.node(base(r))?;
        }
        Ok(self.consts.get(&key).cloned())
    }

    /// The one integer of the constant `r` (an axis).
    fn int(&mut self, node: &str, r: &str, what: &'static str) -> Result<i64, GraphError> {
        match self.ints(node, r, what)?[..] {
            [v] => Ok(v),
            _ => Err(GraphError::NotConstant {
                node: node.to_string(),
                what,
            }),
        }
    }

    fn ints(&mut self, node: &str, r: &str, what: &'static str) -> Result<Vec<i64>, GraphError> {
        self.constant(r)?
            .and_then(|c| c.ints().map(<[i64]>::to_vec))
            .ok_or_else(|| GraphError::NotConstant {
                node: node.to_string(),
                what,
            })
    }

    fn fresh_name(&mut self, hint: &str) -> String {
        self.fresh += 1;
        format!("{hint}/onnx{}", self.fresh)
    }

    /// Adds the ONNX node `op` and returns its (first) output, of `shape`.
    fn emit(
        &mut self,
        op: &str,
        inputs: Vec<String>,
        attrs: Vec<pb::AttributeProto>,
        hint: &str,
        shape: Vec<usize>,
    ) -> Val {
        let name = self.fresh_name(hint);
        self.onnx.push(pb::NodeProto {
            input: inputs,
            output: vec![name.clone()],
            name: name.clone(),
            op_type: op.to_string(),
            attribute: attrs,
            ..Default::default()
        });
        Val { name, shape }
    }

    fn initializer(&mut self, hint: &str, c: Const) -> String {
        let name = self.fresh_name(hint);
        self.initializers.push(c.proto(&name));
        name
    }

    fn int_const(&mut self, hint: &str, v: &[i64]) -> String {
        self.initializer(hint, Const::I64(vec![v.len()], v.to_vec()))
    }

    fn transpose(&mut self, x: Val, perm: &[usize], hint: &str) -> Val {
        let shape = perm.iter().map(|&p| x.shape[p]).collect();
        let perm: Vec<i64> = perm.iter().map(|&p| p as i64).collect();
        self.emit(
            "Transpose",
            vec![x.name],
            vec![ints_attr("perm", &perm)],
            hint,
            shape,
        )
    }

    /// Translates node `name` (its inputs first), recording its outputs.
    fn node(&mut self, name: &str) -> Result<(), GraphError> {
        let n = *self
            .nodes
            .get(name)
            .ok_or_else(|| GraphError::MissingInput {
                node: name.to_string(),
                input: name.to_string(),
            })?;
        let key0 = format!("{name}:0");
        let unsupported = || GraphError::Unsupported {
            node: n.name.clone(),
            op: n.op.clone(),
        };
        let input = |i: usize| n.input.get(i).cloned().ok_or_else(unsupported);
        let out = match n.op.as_str() {
            "Const" => {
                let c = self.weights.get(name).cloned().ok_or_else(unsupported)?;
                self.consts.insert(key0, c);
                return Ok(());
            }
            "Placeholder" => {
                let shape = self
                    .placeholders
                    .get(name)
                    .cloned()
                    .ok_or_else(unsupported)?;
                Val {
                    name: key0.clone(),
                    shape,
                }
            }
            "Identity" => {
                let r = input(0)?;
                if let Some(c) = self.constant(&r)? {
                    self.consts.insert(key0, c);
                    return Ok(());
                }
                self.value(&r)?
            }
            "Add" | "AddV2" => {
                let (a, b) = (input(0)?, input(1)?);
                if let (Some(Const::I64(s, x)), Some(Const::I64(_, y))) =
                    (self.constant(&a)?, self.constant(&b)?)
                    && x.len() == y.len()
                {
                    let v = x.iter().zip(&y).map(|(p, q)| p + q).collect();
                    self.consts.insert(key0, Const::I64(s, v));
                    return Ok(());
                }
                let (a, b) = (self.value(&a)?, self.value(&b)?);
                let shape = broadcast(&a.shape, &b.shape).ok_or_else(unsupported)?;
                self.emit("Add", vec![a.name, b.name], vec![], name, shape)
            }
            "SparseToDense" => {
                let idx = self.ints(name, &input(0)?, "indices")?;
                let shape = self.ints(name, &input(1)?, "shape")?;
                let vals = self.ints(name, &input(2)?, "values")?;
                let dflt = self.ints(name, &input(3)?, "default")?;
                let (&[len], &[fill]) = (&shape[..], &dflt[..]) else {
                    return Err(unsupported());
                };
                let mut v = vec![fill; len.max(0) as usize];
                for (k, &i) in idx.iter().enumerate() {
                    let x = *vals
                        .get(if vals.len() == 1 { 0 } else { k })
                        .ok_or_else(unsupported)?;
                    *usize::try_from(i)
                        .ok()
                        .and_then(|i| v.get_mut(i))
                        .ok_or_else(unsupported)? = x;
                }
                self.consts.insert(key0, Const::I64(vec![v.len()], v));
                return Ok(());
            }
            "Sigmoid" => {
                let x = self.value(&input(0)?)?;
                self.emit("Sigmoid", vec![x.name], vec![], name, x.shape)
            }
            "LeakyRelu" => {
                let alpha = n
                    .attr
                    .get("alpha")
                    .and_then(|a| a["f"].as_f64())
                    .unwrap_or(0.2);
                let x = self.value(&input(0)?)?;
                let attrs = vec![float_attr("alpha", alpha as f32)];
                self.emit("LeakyRelu", vec![x.name], attrs, name, x.shape)
            }
            "Transpose" => {
                let perm = self.ints(name, &input(1)?, "permutation")?;
                let x = self.value(&input(0)?)?;
                let mut sorted = perm.clone();
                sorted.sort_unstable();
                if !sorted.iter().copied().eq(0..x.shape.len() as i64) {
                    return Err(unsupported());
                }
                let perm: Vec<usize> = perm.iter().map(|&p| p as usize).collect();
                self.transpose(x, &perm, name)
            }
            "Reshape" => {
                let target = self.ints(name, &input(1)?, "shape")?;
                let x = self.value(&input(0)?)?;
                let shape = reshaped(&x.shape, &target).ok_or_else(unsupported)?;
                let s = self.int_const(name, &target);
                self.emit("Reshape", vec![x.name, s], vec![], name, shape)
            }
            "Pad" | "PadV2" => {
                let pads = self.ints(name, &input(1)?, "paddings")?;
                let fill = match n.input.get(2) {
                    Some(r) => match self.constant(r)? {
                        Some(Const::F32(_, v)) if v.len() == 1 => v[0],
                        _ => return Err(unsupported()),
                    },
                    None => 0.0,
                };
                let x = self.value(&input(0)?)?;
                if pads.len() != 2 * x.shape.len() || pads.iter().any(|&p| p < 0) {
                    return Err(unsupported());
                }
                let shape = x
                    .shape
                    .iter()
                    .enumerate()
                    .map(|(i, &d)| d + (pads[2 * i] + pads[2 * i + 1]) as usize)
                    .collect();
                // TF: [[before, after]] per axis; ONNX: all befores, then all afters.
                let onnx_pads: Vec<i64> = pads
                    .iter()
                    .step_by(2)
                    .chain(pads.iter().skip(1).step_by(2))
                    .copied()
                    .collect();
                let p = self.int_const(name, &onnx_pads);
                let f = self.initializer(name, Const::F32(vec![], vec![fill]));
                self.emit("Pad", vec![x.name, p, f], vec![], name, shape)
            }
            "ConcatV2" => {
                let (axis_ref, parts) = n.input.split_last().ok_or_else(unsupported)?;
                let axis = self.int(name, axis_ref, "axis")?;
                let mut vals = Vec::new();
                for p in parts {
                    vals.push(self.value(p)?);
                }
                let rank = vals.first().ok_or_else(unsupported)?.shape.len();
                if rank == 0 || vals.iter().any(|v| v.shape.len() != rank) {
                    return Err(unsupported());
                }
                let ax = axis.rem_euclid(rank as i64) as usize;
                let mut shape = vals[0].shape.clone();
                shape[ax] = vals.iter().map(|v| v.shape[ax]).sum();
                let names = vals.into_iter().map(|v| v.name).collect();
                self.emit(
                    "Concat",
                    names,
                    vec![int_attr("axis", ax as i64)],
                    name,
                    shape,
                )
            }
            "SplitV" => {
                let sizes = self.ints(name, &input(1)?, "split sizes")?;
                let axis = self.int(name, &input(2)?, "split axis")?;
                let x = self.value(&input(0)?)?;
                if x.shape.is_empty() || sizes.iter().any(|&s| s < 0) {
                    return Err(unsupported());
                }
                let ax = axis.rem_euclid(x.shape.len() as i64) as usize;
                if sizes.iter().sum::<i64>() != x.shape[ax] as i64 {
                    return Err(unsupported());
                }
                let s = self.int_const(name, &sizes);
                let outs: Vec<String> = (0..sizes.len()).map(|_| self.fresh_name(name)).collect();
                self.onnx.push(pb::NodeProto {
                    input: vec![x.name, s],
                    output: outs.clone(),
                    name: format!("{name}/split"),
                    op_type: "Split".into(),
                    attribute: vec![int_attr("axis", ax as i64)],
                    ..Default::default()
                });
                for (i, (o, &size)) in outs.into_iter().zip(&sizes).enumerate() {
                    let mut shape = x.shape.clone();
                    shape[ax] = size as usize;
                    self.emitted
                        .insert(format!("{name}:{i}"), Val { name: o, shape });
                }
                return Ok(());
            }
            "Conv2D" => self.conv(n, &input(0)?, &input(1)?)?,
            "MaxPool" => {
                nhwc(n)?;
                let k = attr_ints(n, "ksize");
                let s = attr_ints(n, "strides");
                if k.len() != 4 || s.len() != 4 {
                    return Err(unsupported());
                }
                let pad = padding(n)?;
                let x = self.value(&input(0)?)?;
                if x.shape.len() != 4 {
                    return Err(unsupported());
                }
                let x = self.transpose(x, &TO_NCHW, name);
                let shape = pooled(&x.shape, &k[1..3], &s[1..3], &[1, 1], pad, x.shape[1]);
                let attrs = vec![
                    ints_attr("kernel_shape", &k[1..3]),
                    ints_attr("strides", &s[1..3]),
                    string_attr("auto_pad", pad),
                ];
                let y = self.emit("MaxPool", vec![x.name], attrs, name, shape);
                self.transpose(y, &TO_NHWC, name)
            }
            "ResizeBilinear" => {
                let size = self.ints(name, &input(1)?, "size")?;
                let flag = |a: &str| {
                    n.attr
                        .get(a)
                        .and_then(|v| v["b"].as_bool())
                        .unwrap_or(false)
                };
                let mode = if flag("align_corners") {
                    "align_corners"
                } else if flag("half_pixel_centers") {
                    "half_pixel"
                } else {
                    "asymmetric"
                };
                let x = self.value(&input(0)?)?;
                if size.len() != 2 || x.shape.len() != 4 {
                    return Err(unsupported());
                }
                let x = self.transpose(x, &TO_NCHW, name);
                let shape = vec![x.shape[0], x.shape[1], size[0] as usize, size[1] as usize];
                let dims: Vec<i64> = shape.iter().map(|&d| d as i64).collect();
                let sizes = self.int_const(name, &dims);
                let attrs = vec![
                    string_attr("mode", "linear"),
                    string_attr("coordinate_transformation_mode", mode),
                ];
                let inputs = vec![x.name, String::new(), String::new(), sizes];
                let y = self.emit("Resize", inputs, attrs, name, shape);
                self.transpose(y, &TO_NHWC, name)
            }
            _ => return Err(unsupported()),
        };
        self.emitted.insert(key0, out);
        Ok(())
    }

    /// TF's NHWC Conv2D with an HWIO kernel as an ONNX Conv, grouped when the kernel sees
    /// fewer channels than the input has (as TF allows).
    fn conv(&mut self, n: &NodeDef, x: &str, k: &str) -> Result<Val, GraphError> {
        nhwc(n)?;
        let name = n.name.as_str();
        let unsupported = || GraphError::Unsupported {
            node: name.to_string(),
            op: n.op.clone(),
        };
        let Some(Const::F32(ks, kv)) = self.constant(k)? else {
            return Err(GraphError::NotConstant {
                node: name.to_string(),
                what: "kernel",
            });
        };
        let s = attr_ints(n, "strides");
        let d = attr_ints(n, "dilations");
        let (s, d) = (
            if s.len() == 4 {
                s[1..3].to_vec()
            } else {
                vec![1, 1]
            },
            if d.len() == 4 {
                d[1..3].to_vec()
            } else {
                vec![1, 1]
            },
        );
        let pad = padding(n)?;
        let [kh, kw, ci, co] = ks[..] else {
            return Err(unsupported());
        };
        let x = self.value(x)?;
        let &[_, _, _, channels] = &x.shape[..] else {
            return Err(unsupported());
        };
        if ci == 0 || channels % ci != 0 || co % (channels / ci) != 0 {
            return Err(unsupported());
        }
        let group = channels / ci;
        // HWIO → OIHW.
        let mut w = vec![0.0f32; kv.len()];
        for y in 0..kh {
            for xx in 0..kw {
                for i in 0..ci {
                    for o in 0..co {
                        w[((o * ci + i) * kh + y) * kw + xx] =
                            kv[((y * kw + xx) * ci + i) * co + o];
                    }
                }
            }
        }
        let wname = self.initializer(name, Const::F32(vec![co, ci, kh, kw], w));
        let x = self.transpose(x, &TO_NCHW, name);
        let kernel = [kh as i64, kw as i64];
        let shape = pooled(&x.shape, &kernel, &s, &d, pad, co);
        let attrs = vec![
            ints_attr("kernel_shape", &kernel),
            string_attr("auto_pad", pad),
            ints_attr("strides", &s),
            ints_attr("dilations", &d),
            int_attr("group", group as i64),
        ];
        let y = self.emit("Conv", vec![x.name, wname], attrs, name, shape);
        Ok(self.transpose(y, &TO_NHWC, name))
    }
}

/// The NCHW output shape of a window of `kernel` at `strides` and `dilations` over the
/// NCHW `input`, with `channels` out.
fn pooled(
    input: &[usize],
    kernel: &[i64],
    strides: &[i64],
    dilations: &[i64],
    pad: &str,
    channels: usize,
) -> Vec<usize> {
    let side = |i: usize| {
        let n = input[2 + i];
        let (k, s) = (
            ((kernel[i] - 1) * dilations[i] + 1) as usize,
            strides[i] as usize,
        );
        if pad == "VALID" {
            (n.saturating_sub(k)) / s + 1
        } else {
            n.div_ceil(s)
        }
    };
    vec![input[0], channels, side(0), side(1)]
}

/// Numpy broadcasting of two shapes.
fn broadcast(a: &[usize], b: &[usize]) -> Option<Vec<usize>> {
    let r = a.len().max(b.len());
    (0..r)
        .map(|i| {
            let x = if i + a.len() >= r {
                a[i + a.len() - r]
            } else {
                1
            };
            let y = if i + b.len() >= r {
                b[i + b.len() - r]
            } else {
                1
            };
            match (x, y) {
                (x, y) if x == y => Some(x),
                (1, y) => Some(y),
                (x, 1) => Some(x),
                _ => None,
            }
        })
        .collect()
}

/// The shape `target` (one `-1` allowed; `0` is not TF's) gives a tensor of `input`.
fn reshaped(input: &[usize], target: &[i64]) -> Option<Vec<usize>> {
    let total: usize = input.iter().product();
    let known: usize = target
        .iter()
        .filter(|&&d| d >= 0)
        .map(|&d| d as usize)
        .product();
    let free = target.iter().filter(|&&d| d < 0).count();
    let out: Vec<usize> = target
        .iter()
        .map(|&d| {
            if d < 0 {
                total / known.max(1)
            } else {
                d as usize
            }
        })
        .collect();
    (free <= 1 && out.iter().product::<usize>() == total).then_some(out)
}

/// The node works on NHWC tensors (the only layout translated).
fn nhwc(n: &NodeDef) -> Result<(), GraphError> {
    match n.attr.get("data_format").and_then(|v| v["s"].as_str()) {
        None | Some("TkhXQw==") => Ok(()),
        Some(_) => Err(GraphError::Unsupported {
            node: n.name.clone(),
            op: format!("{} (not NHWC)", n.op),
        }),
    }
}

/// The ONNX `auto_pad` of a TF `padding` attribute (base64 in TF.js JSON).
fn padding(n: &NodeDef) -> Result<&'static str, GraphError> {
    match n.attr.get("padding").and_then(|v| v["s"].as_str()) {
        Some("VkFMSUQ=") => Ok("VALID"),
        Some("U0FNRQ==") => Ok("SAME_UPPER"),
        other => Err(GraphError::Unsupported {
            node: n.name.clone(),
            op: format!("{} (padding {other:?})", n.op),
        }),
    }
}

fn attr_ints(n: &NodeDef, key: &str) -> Vec<i64> {
    n.attr
        .get(key)
        .and_then(|v| v["list"]["i"].as_array())
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().and_then(|s| s.parse().ok()).or(x.as_i64()))
                .collect()
        })
        .unwrap_or_default()
}

fn ints_attr(name: &str, v: &[i64]) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Ints as i32,
        ints: v.to_vec(),
        ..Default::default()
    }
}

fn int_attr(name: &str, v: i64) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Int as i32,
        i: v,
        ..Default::default()
    }
}

fn float_attr(name: &str, v: f32) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Float as i32,
        f: v,
        ..Default::default()
    }
}

fn string_attr(name: &str, v: &str) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::String as i32,
        s: v.as_bytes().to_vec(),
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tract_onnx::prelude::*;

    /// A TF.js graph: NHWC input 1×5×6×4 → grouped 3×3 Conv2D (2 groups, stride 2,
    /// SAME) → + bias → LeakyRelu, with weights `kernel` (3×3×2×4, HWIO) and `bias`.
    fn graph(kernel: &[f32], bias: &[f32]) -> (String, Vec<u8>) {
        let json = r#"{
          "format": "graph-model",
          "signature": {
            "inputs": {"x:0": {"name": "x:0", "tensorShape": {"dim": [{"size": "1"}, {"size": "5"}, {"size": "6"}, {"size": "4"}]}}},
            "outputs": {"y:0": {"name": "y:0"}}
          },
          "modelTopology": {"node": [
            {"name": "x", "op": "Placeholder"},
            {"name": "k", "op": "Const"},
            {"name": "b", "op": "Const"},
            {"name": "conv", "op": "Conv2D", "input": ["x", "k"], "attr": {
              "data_format": {"s": "TkhXQw=="}, "padding": {"s": "U0FNRQ=="},
              "strides": {"list": {"i": ["1", "2", "2", "1"]}},
              "dilations": {"list": {"i": ["1", "1", "1", "1"]}}}},
            {"name": "add", "op": "AddV2", "input": ["conv", "b"]},
            {"name": "y", "op": "LeakyRelu", "input": ["add"], "attr": {"alpha": {"f": 0.1}}}
          ]},
          "weightsManifest": [{"paths": ["w.bin"], "weights": [
            {"name": "k", "shape": [3, 3, 2, 4], "dtype": "float32", "quantization": {"dtype": "float16", "original_dtype": "float32"}},
            {"name": "b", "shape": [4], "dtype": "float32"}
          ]}]
        }"#;
        let mut bin: Vec<u8> = kernel
            .iter()
            .flat_map(|&v| f16::from_f32(v).to_le_bytes())
            .collect();
        bin.extend(bias.iter().flat_map(|v| v.to_le_bytes()));
        (json.to_string(), bin)
    }

    #[test]
    fn a_grouped_strided_nhwc_convolution_runs_as_tensorflow_computes_it() {
        let (h, w, c, co, k) = (5usize, 6usize, 4usize, 4usize, 3usize);
        // Values exact in float16, so that the reference needs no rounding.
        let kernel: Vec<f32> = (0..k * k * 2 * co)
            .map(|i| ((i * 7 % 11) as f32 - 5.0) / 8.0)
            .collect();
        let bias = [0.5f32, -0.25, 0.0, 1.0];
        let x: Vec<f32> = (0..h * w * c)
            .map(|i| ((i * 5 % 13) as f32 - 6.0) / 4.0)
            .collect();
        let (json, bin) = graph(&kernel, &bias);
        let t = translate(&json, &bin).unwrap();
        assert_eq!(t.output_shapes, vec![vec![1, 3, 3, co]]);
        let plan = tract_onnx::onnx()
            .model_for_proto_model(&t.model)
            .unwrap()
            .into_optimized()
            .unwrap()
            .into_runnable()
            .unwrap();
        let input = Tensor::from_shape(&[1, h, w, c], &x).unwrap();
        let out = plan.run(tvec!(input.into())).unwrap();
        let got = out[0].to_plain_array_view::<f32>().unwrap();
        // TF's SAME at stride 2: output ceil(n / 2), padding (out−1)·2 + k − n, the odd
        // pixel after. Groups: output channels 0–1 see input channels 0–1, 2–3 see 2–3.
        let (oh, ow) = (h.div_ceil(2), w.div_ceil(2));
        let pad = |n: usize, o: usize| ((o - 1) * 2 + k).saturating_sub(n) / 2;
        let (py, px) = (pad(h, oh), pad(w, ow));
        for oy in 0..oh {
            for ox in 0..ow {
                for o in 0..co {
                    let g = o / 2;
                    let mut sum = bias[o];
                    for ky in 0..k {
                        for kx in 0..k {
                            let (iy, ix) = (
                                (oy * 2 + ky) as isize - py as isize,
                                (ox * 2 + kx) as isize - px as isize,
                            );
                            if iy < 0 || ix < 0 || iy >= h as isize || ix >= w as isize {
                                continue;
                            }
                            for i in 0..2 {
                                let xv = x[(iy as usize * w + ix as usize) * c + g * 2 + i];
                                sum += xv * kernel[((ky * k + kx) * 2 + i) * co + o];
                            }
                        }
                    }
                    let want = if sum > 0.0 { sum } else { 0.1 * sum };
                    let v = got[[0, oy, ox, o]];
                    assert!(
                        (v - want).abs() < 1e-4,
                        "({oy},{ox},{o}): {v} against {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn an_operation_it_does_not_translate_is_named() {
        let (json, bin) = graph(&[0.0; 72], &[0.0; 4]);
        let json = json.replace("\"LeakyRelu\"", "\"Softplus\"");
        let e = translate(&json, &bin).err().unwrap().to_string();
        assert_eq!(
            e,
            "node y (Softplus) is not supported by smalpets' TF.js translation"
        );
        let e = translate(&graph(&[0.0; 72], &[0.0; 4]).0, &[0u8; 10])
            .err()
            .unwrap()
            .to_string();
        assert_eq!(e, "the weights file holds 10 bytes, the manifest needs 160");
    }
}
