//! Reading the builder's inputs from files, for `smalpets model build`: a template mesh
//! (OBJ, or an `.npz` holding `v_template` and `f` — the layout of the SMAL topology file
//! in `../shared/data/smal`, which may also carry `face_part`, `joint_names` and
//! `family_mean_vertices`), per-face part labels (JSON or NPZ), a kinematic tree (JSON
//! or NPZ: `parents` or a 2 × J `kintree_table`), and example shapes (OBJ meshes with the
//! template's topology, or NPZ stacks of them).

use std::path::{Path, PathBuf};

use super::{BuildInput, ExampleShape, ShapeBasis};
use crate::{SMAL_JOINT_NAMES, SmalError};

/// The files (and names) `smalpets model build` was given.
#[derive(Debug, Clone, Default)]
pub struct BuildFiles {
    pub template: PathBuf,
    /// Part labels; may be omitted when the template `.npz` holds `face_part`.
    pub parts: Option<PathBuf>,
    pub parents: PathBuf,
    /// Joint names given directly; otherwise read from the parents or template file,
    /// else SMAL's names for a 35-joint tree, else `joint0`, `joint1`, ….
    pub joint_names: Option<Vec<String>>,
    /// Example shapes; when empty, a template `.npz` with `family_mean_vertices` supplies
    /// them.
    pub shapes: Vec<PathBuf>,
    pub name: String,
}

/// Reads every input file into a [`BuildInput`].
pub fn read_build_input(files: &BuildFiles) -> Result<BuildInput, SmalError> {
    let template = read_template(&files.template)?;
    let face_parts = match (&files.parts, template.face_parts.clone()) {
        (Some(p), _) => read_parts(p)?,
        (None, Some(fp)) => fp,
        (None, None) => {
            return Err(invalid(
                &files.template,
                "face_part",
                "is missing, and no --parts file was given",
            ));
        }
    };
    let (parents, tree_names) = read_parents(&files.parents)?;
    let joint_names = files
        .joint_names
        .clone()
        .or(tree_names)
        .or(template
            .joint_names
            .clone()
            .filter(|n| n.len() == parents.len()))
        .unwrap_or_else(|| default_joint_names(parents.len()));

    let mut examples = Vec::new();
    for p in &files.shapes {
        examples.extend(read_shapes(p)?);
    }
    if files.shapes.is_empty() {
        examples = template.examples;
    }
    let shapes = if examples.is_empty() {
        ShapeBasis::None
    } else {
        ShapeBasis::Examples(examples)
    };
    Ok(BuildInput {
        name: files.name.clone(),
        v_template: template.vertices,
        faces: template.faces,
        face_parts,
        skin_parts: None,
        parents,
        joint_names,
        shapes,
    })
}

fn default_joint_names(n: usize) -> Vec<String> {
    if n == SMAL_JOINT_NAMES.len() {
        SMAL_JOINT_NAMES.iter().map(|s| s.to_string()).collect()
    } else {
        (0..n).map(|j| format!("joint{j}")).collect()
    }
}

fn invalid(path: &Path, field: &str, problem: impl Into<String>) -> SmalError {
    SmalError::Invalid {
        path: path.to_path_buf(),
        field: field.into(),
        problem: problem.into(),
    }
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

fn unsupported(path: &Path, what: &str, kinds: &str) -> SmalError {
    invalid(
        path,
        what,
        format!("cannot be read from a file of this kind (expected {kinds})"),
    )
}

struct Template {
    vertices: Vec<f32>,
    faces: Vec<[u32; 3]>,
    face_parts: Option<Vec<u32>>,
    joint_names: Option<Vec<String>>,
    examples: Vec<ExampleShape>,
}

fn read_template(path: &Path) -> Result<Template, SmalError> {
    match extension(path).as_str() {
        "obj" => {
            let (vertices, faces) = read_obj(path)?;
            Ok(Template {
                vertices,
                faces,
                face_parts: None,
                joint_names: None,
                examples: Vec::new(),
            })
        }
        "npz" => {
            let mut z = Npz::open(path)?;
            let vertices = z.require_rows(&["v_template", "vertices", "v"], 3)?.1;
            let faces = z.require_rows(&["f", "faces"], 3)?.1;
            let faces = to_faces(path, "f", &faces)?;
            let face_parts = match z.rows(&["face_part", "face_parts"], 1)? {
                Some((name, v)) => Some(to_indices(path, name, &v)?),
                None => None,
            };
            let joint_names = z.strings("joint_names")?;
            let examples = z.shape_stack(&["family_mean_vertices", "shapes"])?;
            Ok(Template {
                vertices: vertices.iter().map(|&x| x as f32).collect(),
                faces,
                face_parts,
                joint_names,
                examples,
            })
        }
        _ => Err(unsupported(
            path,
            "template",
            "an .obj mesh or an .npz of arrays",
        )),
    }
}

fn read_obj(path: &Path) -> Result<(Vec<f32>, Vec<[u32; 3]>), SmalError> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let file = std::fs::File::open(path).map_err(|source| SmalError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    // Materials are not needed, and `tobj` 4 panics on some malformed MTL files: never
    // read them.
    let (models, _) = tobj::load_obj_buf(&mut std::io::BufReader::new(file), &opts, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| invalid(path, "mesh", format!("is not a readable OBJ mesh ({e})")))?;
    let mut verts = Vec::new();
    let mut faces = Vec::new();
    for m in models {
        let base = (verts.len() / 3) as u32;
        faces.extend(
            m.mesh
                .indices
                .chunks_exact(3)
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
        verts.extend(m.mesh.positions);
    }
    if faces.is_empty() {
        return Err(invalid(path, "mesh", "has no triangles"));
    }
    Ok((verts, faces))
}

fn read_json(path: &Path) -> Result<serde_json::Value, SmalError> {
    let text = std::fs::read_to_string(path).map_err(|source| SmalError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text)
        .map_err(|e| invalid(path, "json", format!("is not valid JSON ({e})")))
}

/// A JSON array of integers, either the whole document or under one of `keys`.
fn json_ints(path: &Path, v: &serde_json::Value, keys: &[&str]) -> Result<Vec<i64>, SmalError> {
    let arr = match v {
        serde_json::Value::Array(a) => Some(a),
        serde_json::Value::Object(o) => keys.iter().find_map(|k| o.get(*k)?.as_array()),
        _ => None,
    }
    .ok_or_else(|| {
        invalid(
            path,
            keys[0],
            format!(
                "was not found (expected an array of integers, or an object with `{}`)",
                keys[0]
            ),
        )
    })?;
    arr.iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_i64()
                .ok_or_else(|| invalid(path, keys[0], format!("entry {i} is not an integer")))
        })
        .collect()
}

fn read_parts(path: &Path) -> Result<Vec<u32>, SmalError> {
    let values: Vec<f64> = match extension(path).as_str() {
        "json" => json_ints(
            path,
            &read_json(path)?,
            &["face_part", "face_parts", "parts"],
        )?
        .into_iter()
        .map(|x| x as f64)
        .collect(),
        "npz" => {
            Npz::open(path)?
                .require_rows(&["face_part", "face_parts", "parts"], 1)?
                .1
        }
        _ => return Err(unsupported(path, "face_part", "a .json or .npz file")),
    };
    to_indices(path, "face_part", &values)
}

fn read_parents(path: &Path) -> Result<(Vec<i32>, Option<Vec<String>>), SmalError> {
    let (parents, names): (Vec<f64>, Option<Vec<String>>) = match extension(path).as_str() {
        "json" => {
            let v = read_json(path)?;
            let names = v.get("joint_names").and_then(|n| {
                n.as_array()?
                    .iter()
                    .map(|s| s.as_str().map(str::to_string))
                    .collect::<Option<Vec<_>>>()
            });
            let p = json_ints(path, &v, &["parents"])?;
            (p.into_iter().map(|x| x as f64).collect(), names)
        }
        "npz" => {
            let mut z = Npz::open(path)?;
            let parents = match z.rows(&["parents"], 1)? {
                Some((_, p)) => p,
                None => {
                    let (shape, t) = z
                        .find(&["kintree_table"])?
                        .ok_or_else(|| {
                            invalid(
                                path,
                                "parents",
                                "is missing (expected `parents` or a 2 × J `kintree_table`)",
                            )
                        })?
                        .1;
                    if shape.len() != 2 || shape[0] != 2 {
                        return Err(invalid(
                            path,
                            "kintree_table",
                            format!("has shape {shape:?}, expected (2, J)"),
                        ));
                    }
                    t[..shape[1] as usize].to_vec()
                }
            };
            (parents, z.strings("joint_names")?)
        }
        _ => return Err(unsupported(path, "parents", "a .json or .npz file")),
    };
    let mut out = Vec::with_capacity(parents.len());
    for (j, &p) in parents.iter().enumerate() {
        // The root may be stored as -1 or as the uint32 wrap-around 4294967295.
        let p = if j == 0 && (p < 0.0 || p >= u32::MAX as f64) {
            -1.0
        } else {
            p
        };
        if p.fract() != 0.0 || p < -1.0 || p >= parents.len() as f64 {
            return Err(invalid(
                path,
                "parents",
                format!("entry {j} ({p}) is not a joint index"),
            ));
        }
        out.push(p as i32);
    }
    if let Some(n) = names.as_ref().filter(|n| n.len() != out.len()) {
        return Err(invalid(
            path,
            "joint_names",
            format!("has {} names for {} joints", n.len(), out.len()),
        ));
    }
    Ok((out, names))
}

fn read_shapes(path: &Path) -> Result<Vec<ExampleShape>, SmalError> {
    match extension(path).as_str() {
        "obj" => Ok(vec![ExampleShape {
            name: path
                .file_stem()
                .and_then(|s| s.to_str())
                .map(str::to_string),
            vertices: read_obj(path)?.0,
        }]),
        "npz" => {
            let ex = Npz::open(path)?.shape_stack(&["family_mean_vertices", "shapes"])?;
            if ex.is_empty() {
                return Err(invalid(
                    path,
                    "shapes",
                    "was not found (expected `family_mean_vertices` or `shapes`, n × V × 3)",
                ));
            }
            Ok(ex)
        }
        _ => Err(unsupported(path, "shapes", "an .obj mesh or an .npz stack")),
    }
}

fn to_indices(path: &Path, field: &str, v: &[f64]) -> Result<Vec<u32>, SmalError> {
    v.iter()
        .enumerate()
        .map(|(i, &x)| {
            if x.fract() == 0.0 && (0.0..u32::MAX as f64).contains(&x) {
                Ok(x as u32)
            } else {
                Err(invalid(
                    path,
                    field,
                    format!("entry {i} ({x}) is not a non-negative integer"),
                ))
            }
        })
        .collect()
}

fn to_faces(path: &Path, field: &str, v: &[f64]) -> Result<Vec<[u32; 3]>, SmalError> {
    Ok(to_indices(path, field, v)?
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect())
}

/// Reorders a column-major (Fortran) array of `shape` into row-major order.
fn fortran_to_c(values: &[f64], shape: &[u64]) -> Vec<f64> {
    let dims: Vec<usize> = shape.iter().map(|&d| d as usize).collect();
    let mut out = Vec::with_capacity(values.len());
    let mut idx = vec![0usize; dims.len()];
    for _ in 0..values.len() {
        // Fortran offset of the current row-major multi-index.
        let mut off = 0;
        for k in (0..dims.len()).rev() {
            off = off * dims[k] + idx[k];
        }
        out.push(values[off]);
        for k in (0..dims.len()).rev() {
            idx[k] += 1;
            if idx[k] < dims[k] {
                break;
            }
            idx[k] = 0;
        }
    }
    out
}

fn corrupt(path: &Path, name: &str, e: impl std::fmt::Display) -> SmalError {
    invalid(path, name, format!("cannot be read ({e})"))
}

/// An open `.npz` with numeric arrays read as f64 whatever their stored type.
struct Npz {
    path: PathBuf,
    archive: npyz::npz::NpzArchive<std::io::BufReader<std::fs::File>>,
}

type Array = (Vec<u64>, Vec<f64>);

impl Npz {
    fn open(path: &Path) -> Result<Self, SmalError> {
        let archive = npyz::npz::NpzArchive::open(path)
            .map_err(|e| invalid(path, "npz", format!("is not a readable .npz archive ({e})")))?;
        Ok(Npz {
            path: path.to_path_buf(),
            archive,
        })
    }

    /// The first of `names` present, with its shape and values.
    fn find<'a>(&mut self, names: &[&'a str]) -> Result<Option<(&'a str, Array)>, SmalError> {
        let path = self.path.clone();
        for &name in names {
            let file = self
                .archive
                .by_name(name)
                .map_err(|e| corrupt(&path, name, e))?;
            let Some(file) = file else { continue };
            let shape = file.shape().to_vec();
            let fortran = file.order() == npyz::Order::Fortran;
            let npyz::DType::Plain(ts) = file.dtype() else {
                return Err(invalid(
                    &path,
                    name,
                    "is a structured array, expected numbers",
                ));
            };
            use npyz::TypeChar::{Float, Int, Uint};
            let values: std::io::Result<Vec<f64>> = match (ts.type_char(), ts.size_field()) {
                (Float, 4) => file
                    .into_vec::<f32>()
                    .map(|v| v.into_iter().map(f64::from).collect()),
                (Float, 8) => file.into_vec::<f64>(),
                (Int, 4) => file
                    .into_vec::<i32>()
                    .map(|v| v.into_iter().map(f64::from).collect()),
                (Int, 8) => file
                    .into_vec::<i64>()
                    .map(|v| v.into_iter().map(|x| x as f64).collect()),
                (Uint, 4) => file
                    .into_vec::<u32>()
                    .map(|v| v.into_iter().map(f64::from).collect()),
                (Uint, 8) => file
                    .into_vec::<u64>()
                    .map(|v| v.into_iter().map(|x| x as f64).collect()),
                _ => {
                    return Err(invalid(
                        &path,
                        name,
                        format!("has dtype {ts}, expected 32/64-bit numbers"),
                    ));
                }
            };
            let mut values = values.map_err(|e| corrupt(&path, name, e))?;
            if fortran {
                values = fortran_to_c(&values, &shape);
            }
            return Ok(Some((name, (shape, values))));
        }
        Ok(None)
    }

    /// The first of `names` present as a `rows × cols` matrix (cols = 1: a vector).
    fn rows<'a>(
        &mut self,
        names: &[&'a str],
        cols: u64,
    ) -> Result<Option<(&'a str, Vec<f64>)>, SmalError> {
        let Some((name, (shape, v))) = self.find(names)? else {
            return Ok(None);
        };
        let ok = if cols == 1 {
            shape.len() == 1
        } else {
            shape.len() == 2 && shape[1] == cols
        };
        if !ok {
            let want = if cols == 1 {
                "(N,)".to_string()
            } else {
                format!("(N, {cols})")
            };
            return Err(invalid(
                &self.path,
                name,
                format!("has shape {shape:?}, expected {want}"),
            ));
        }
        Ok(Some((name, v)))
    }

    fn require_rows<'a>(
        &mut self,
        names: &[&'a str],
        cols: u64,
    ) -> Result<(&'a str, Vec<f64>), SmalError> {
        self.rows(names, cols)?
            .ok_or_else(|| invalid(&self.path, names[0], "is missing"))
    }

    /// A string array, if present.
    fn strings(&mut self, name: &str) -> Result<Option<Vec<String>>, SmalError> {
        let path = self.path.clone();
        let file = self
            .archive
            .by_name(name)
            .map_err(|e| corrupt(&path, name, e))?;
        let Some(file) = file else { return Ok(None) };
        let v = file
            .into_vec::<String>()
            .map_err(|e| corrupt(&path, name, e))?;
        Ok(Some(v))
    }

    /// An `n × V × 3` stack of example shapes (named by `family_names` when present).
    fn shape_stack(&mut self, names: &[&str]) -> Result<Vec<ExampleShape>, SmalError> {
        let Some((name, (shape, v))) = self.find(names)? else {
            return Ok(Vec::new());
        };
        if shape.len() != 3 || shape[2] != 3 {
            return Err(invalid(
                &self.path,
                name,
                format!("has shape {shape:?}, expected (n, V, 3)"),
            ));
        }
        let family_names = self.strings("family_names")?;
        let per = (shape[1] * 3) as usize;
        Ok(v.chunks_exact(per.max(1))
            .enumerate()
            .map(|(i, c)| ExampleShape {
                name: family_names.as_ref().and_then(|n| n.get(i).cloned()),
                vertices: c.iter().map(|&x| x as f32).collect(),
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fortran_order_is_transposed() {
        // [[1, 2, 3], [4, 5, 6]] stored column-major.
        let f = [1.0, 4.0, 2.0, 5.0, 3.0, 6.0];
        assert_eq!(
            fortran_to_c(&f, &[2, 3]),
            vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
        );
        // 2 × 2 × 2: element (i, j, k) = 100i + 10j + k.
        let mut f = vec![0.0; 8];
        for i in 0..2 {
            for j in 0..2 {
                for k in 0..2 {
                    f[i + 2 * (j + 2 * k)] = (100 * i + 10 * j + k) as f64;
                }
            }
        }
        let c = fortran_to_c(&f, &[2, 2, 2]);
        assert_eq!(c, vec![0.0, 1.0, 10.0, 11.0, 100.0, 101.0, 110.0, 111.0]);
    }
}
