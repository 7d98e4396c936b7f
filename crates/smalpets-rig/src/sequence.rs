//! Sequences that drive an avatar frame by frame instead of a clip:
//!
//! - [`PoseSequence`]: per-frame body pose arrays, as GART ships its SMAL motions
//!   (`poses`: F × 35 × 3 or F × 105 axis-angle radians in SMAL joint order, optional
//!   `trans`/`transl`: F × 3, optional `fps`), from JSON, `.npz`, or a motion file's
//!   `[sequence]` table. JSON may also list `frames` of body parameters
//!   (`{"pose": [...], "transl": [...]}`). The root joint's rotation and the
//!   translation are taken relative to the first frame, so the sequence starts where
//!   the avatar stands and faces; the other joints' rotations apply on top of the
//!   avatar's fitted pose, as every motion does.
//! - [`MeshSequence`]: a folder of OBJ/PLY meshes with the body's topology (same
//!   vertices in the same order, e.g. ActionMesh output re-meshed onto SMAL), in the
//!   avatar's world frame, one per frame in file-name order.

use std::path::{Path, PathBuf};

use glam::{Quat, Vec3};
use serde_json::Value;

use crate::error::RigError;

/// Frames per second when a sequence file does not say.
pub const DEFAULT_FPS: f32 = 30.0;

/// An `.npz` array: shape and values.
type Array = (Vec<u64>, Vec<f32>);

/// Per-frame pose arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseSequence {
    pub fps: f32,
    /// Per frame, J × 3 axis-angle radians.
    pub poses: Vec<Vec<f32>>,
    /// Per frame, the global translation (model units), when given.
    pub transl: Option<Vec<[f32; 3]>>,
    pub looping: bool,
}

/// All numbers of a nested JSON array, flattened; `None` if anything else is inside.
fn numbers(v: &Value, out: &mut Vec<f32>) -> Option<()> {
    match v {
        Value::Number(n) => out.push(n.as_f64()? as f32),
        Value::Array(a) => a.iter().try_for_each(|x| numbers(x, out))?,
        _ => return None,
    }
    Some(())
}

fn rows(v: &Value, width: usize, what: &str, path: &Path) -> Result<Vec<Vec<f32>>, RigError> {
    let bad = |p: String| RigError::bad_file(path, format!("`{what}` {p}"));
    let frames = v
        .as_array()
        .ok_or_else(|| bad("is not an array of frames".into()))?;
    frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut row = Vec::new();
            numbers(f, &mut row)
                .ok_or_else(|| bad(format!("frame {i} holds something other than numbers")))?;
            if width > 0 && row.len() != width {
                return Err(bad(format!(
                    "frame {i} has {} numbers, expected {width}",
                    row.len()
                )));
            }
            Ok(row)
        })
        .collect()
}

impl PoseSequence {
    /// Reads `.json` or `.npz`.
    pub fn read(path: &Path) -> Result<Self, RigError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if ext.as_deref() == Some("npz") {
            return Self::read_npz(path);
        }
        let text = std::fs::read_to_string(path).map_err(|source| RigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        let v: Value = serde_json::from_str(&text)
            .map_err(|e| RigError::bad_file(path, crate::pose::oneline(&e)))?;
        Self::from_value(&v, path)
    }

    /// From a parsed JSON (or TOML, converted) table; `path` names it in errors.
    pub fn from_value(v: &Value, path: &Path) -> Result<Self, RigError> {
        let fps = match v.get("fps") {
            None => DEFAULT_FPS,
            Some(f) => f
                .as_f64()
                .map(|x| x as f32)
                .ok_or_else(|| RigError::bad_file(path, "`fps` is not a number"))?,
        };
        let looping = v.get("loop").and_then(Value::as_bool).unwrap_or(false);
        let (poses, transl) = if let Some(frames) = v.get("frames") {
            let list = frames
                .as_array()
                .ok_or_else(|| RigError::bad_file(path, "`frames` is not an array"))?;
            let pick = |key: &str| -> Value {
                Value::Array(
                    list.iter()
                        .map(|f| f.get(key).cloned().unwrap_or(Value::Null))
                        .collect(),
                )
            };
            let has_t = list.iter().any(|f| f.get("transl").is_some());
            (
                rows(&pick("pose"), 0, "frames[].pose", path)?,
                has_t.then(|| pick("transl")),
            )
        } else {
            let poses = v
                .get("poses")
                .ok_or_else(|| RigError::bad_file(path, "it has neither `poses` nor `frames`"))?;
            (
                rows(poses, 0, "poses", path)?,
                v.get("trans").or(v.get("transl")).cloned(),
            )
        };
        let transl = match transl {
            None => None,
            Some(t) => Some(
                rows(&t, 3, "transl", path)?
                    .into_iter()
                    .map(|r| [r[0], r[1], r[2]])
                    .collect(),
            ),
        };
        Self::new(fps, poses, transl, looping, path)
    }

    fn read_npz(path: &Path) -> Result<Self, RigError> {
        let bad = |p: String| RigError::bad_file(path, p);
        let mut npz = npyz::npz::NpzArchive::open(path)
            .map_err(|e| bad(format!("is not a readable .npz archive ({e})")))?;
        let mut get = |names: &[&str]| -> Result<Option<Array>, RigError> {
            for &name in names {
                let Some(arr) = npz
                    .by_name(name)
                    .map_err(|e| bad(format!("array `{name}` is unreadable ({e})")))?
                else {
                    continue;
                };
                let shape = arr.shape().to_vec();
                if arr.order() == npyz::Order::Fortran {
                    return Err(bad(format!(
                        "array `{name}` is Fortran-ordered; save it C-ordered"
                    )));
                }
                let npyz::DType::Plain(ts) = arr.dtype() else {
                    return Err(bad(format!("array `{name}` is not numeric")));
                };
                let values = match (ts.type_char(), ts.size_field()) {
                    (npyz::TypeChar::Float, 4) => arr.into_vec::<f32>(),
                    (npyz::TypeChar::Float, 8) => arr
                        .into_vec::<f64>()
                        .map(|v| v.into_iter().map(|x| x as f32).collect()),
                    _ => {
                        return Err(bad(format!(
                            "array `{name}` has dtype {ts}, expected float32/64"
                        )));
                    }
                }
                .map_err(|e| bad(format!("array `{name}` is unreadable ({e})")))?;
                return Ok(Some((shape, values)));
            }
            Ok(None)
        };
        let (shape, poses) =
            get(&["poses", "pose"])?.ok_or_else(|| bad("it has no `poses` array".into()))?;
        let frames = *shape.first().unwrap_or(&0) as usize;
        let width = poses.len().checked_div(frames).unwrap_or(0);
        let poses: Vec<Vec<f32>> = poses.chunks(width.max(1)).map(<[f32]>::to_vec).collect();
        let transl = match get(&["trans", "transl"])? {
            Some((_, t)) if t.len() == 3 * frames => {
                Some(t.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
            }
            Some(_) => {
                return Err(bad(format!(
                    "`trans` must be {frames} × 3, one row per pose"
                )));
            }
            None => None,
        };
        let fps = get(&["fps", "frame_rate"])?
            .and_then(|(_, v)| v.first().copied())
            .unwrap_or(DEFAULT_FPS);
        Self::new(fps, poses, transl, false, path)
    }

    fn new(
        fps: f32,
        poses: Vec<Vec<f32>>,
        transl: Option<Vec<[f32; 3]>>,
        looping: bool,
        path: &Path,
    ) -> Result<Self, RigError> {
        let bad = |p: String| RigError::bad_file(path, p);
        if !(fps.is_finite() && fps > 0.0) {
            return Err(bad(format!("fps {fps} is not a positive number")));
        }
        let width = poses.first().map_or(0, Vec::len);
        if poses.is_empty() || width == 0 || !width.is_multiple_of(3) {
            return Err(bad(
                "the pose arrays must be non-empty with 3 numbers per joint".into(),
            ));
        }
        if let Some(i) = poses.iter().position(|p| p.len() != width) {
            return Err(bad(format!(
                "frame {i} has {} pose values but frame 0 has {width}",
                poses[i].len()
            )));
        }
        let finite = poses
            .iter()
            .flatten()
            .chain(transl.iter().flatten().flatten());
        if finite.into_iter().any(|x| !x.is_finite()) {
            return Err(bad(
                "a pose or translation value is not a finite number".into()
            ));
        }
        if let Some(t) = &transl
            && t.len() != poses.len()
        {
            return Err(bad(format!(
                "{} translations for {} poses",
                t.len(),
                poses.len()
            )));
        }
        Ok(Self {
            fps,
            poses,
            transl,
            looping,
        })
    }

    /// Seconds: a looping sequence returns from its last frame to its first in one
    /// frame's time.
    pub fn duration(&self) -> f32 {
        let n = self.poses.len() as f32;
        if self.looping {
            n / self.fps
        } else {
            (n - 1.0) / self.fps
        }
    }

    /// Joint rotations for a `joints`-joint model and root offset (model units) at `t`
    /// seconds, interpolated between frames by slerp.
    pub fn sample(&self, t: f32, joints: usize) -> (Vec<Quat>, Vec3) {
        let n = self.poses.len();
        let f = if self.looping {
            (t * self.fps).rem_euclid(n as f32)
        } else {
            (t * self.fps).clamp(0.0, (n - 1) as f32)
        };
        let i0 = (f.floor() as usize).min(n - 1);
        let i1 = if self.looping {
            (i0 + 1) % n
        } else {
            (i0 + 1).min(n - 1)
        };
        let u = f - i0 as f32;
        let q = |i: usize, j: usize| {
            Quat::from_scaled_axis(Vec3::from_slice(&self.poses[i][3 * j..3 * j + 3]))
        };
        let common = joints.min(self.poses[0].len() / 3);
        let mut pose = vec![Quat::IDENTITY; joints];
        for (j, out) in pose.iter_mut().enumerate().take(common) {
            let r = q(i0, j).slerp(q(i1, j), u);
            *out = if j == 0 { r * q(0, 0).conjugate() } else { r };
        }
        let root = self.transl.as_ref().map_or(Vec3::ZERO, |t| {
            let v = |i: usize| Vec3::from_array(t[i]);
            v(i0).lerp(v(i1), u) - v(0)
        });
        (pose, root)
    }
}

/// A folder of meshes with the body's topology, one per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshSequence {
    /// Per frame, `V × 3` vertices.
    pub frames: Vec<Vec<f32>>,
    pub files: Vec<PathBuf>,
}

impl MeshSequence {
    /// Reads every `.obj` and `.ply` in `dir` (file-name order); each must have
    /// `verts` vertices and, where it lists faces, exactly `faces`.
    pub fn read_dir(dir: &Path, verts: usize, faces: &[[u32; 3]]) -> Result<Self, RigError> {
        let entries = std::fs::read_dir(dir).map_err(|source| RigError::Read {
            path: dir.to_path_buf(),
            source,
        })?;
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| e.eq_ignore_ascii_case("obj") || e.eq_ignore_ascii_case("ply"))
            })
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(RigError::bad_file(
                dir,
                "the folder holds no .obj or .ply meshes",
            ));
        }
        let frames = files
            .iter()
            .map(|f| read_mesh(f, verts, faces))
            .collect::<Result<_, _>>()?;
        Ok(Self { frames, files })
    }
}

/// One mesh's vertices, checked against the body's topology.
fn read_mesh(path: &Path, verts: usize, faces: &[[u32; 3]]) -> Result<Vec<f32>, RigError> {
    let is_ply = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ply"));
    let (v, f) = if is_ply {
        read_ply(path)?
    } else {
        read_obj(path)?
    };
    if v.len() != 3 * verts {
        return Err(RigError::Topology {
            path: path.to_path_buf(),
            got: v.len() / 3,
            want: verts,
        });
    }
    if !f.is_empty() && f != faces {
        return Err(RigError::bad_file(
            path,
            format!(
                "its {} faces are not the body's {} faces (a mesh sequence must have the body's topology)",
                f.len(),
                faces.len()
            ),
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(RigError::bad_file(
            path,
            "a vertex coordinate is not a finite number",
        ));
    }
    Ok(v)
}

/// Vertices in file order and fan-triangulated faces of an OBJ (only `v` and `f` read;
/// negative indices count back from the last vertex so far). Not `tobj`, which the
/// asset importer uses: it renumbers vertices in the order faces first use them and
/// drops vertices no face uses, and a sequence frame must keep the body's vertex order.
fn read_obj(path: &Path) -> Result<(Vec<f32>, Vec<[u32; 3]>), RigError> {
    let text = std::fs::read_to_string(path).map_err(|source| RigError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let (mut v, mut f) = (Vec::new(), Vec::new());
    for (n, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        let bad = || RigError::bad_file(path, format!("line {} is not a valid `{line}`", n + 1));
        match it.next() {
            Some("v") => {
                for _ in 0..3 {
                    v.push(
                        it.next()
                            .and_then(|x| x.parse::<f32>().ok())
                            .ok_or_else(bad)?,
                    );
                }
            }
            Some("f") => {
                let seen = (v.len() / 3) as i64;
                let idx: Vec<u32> = it
                    .map(|c| {
                        c.split('/')
                            .next()
                            .and_then(|i| i.parse::<i64>().ok())
                            .and_then(|i| match i {
                                1.. => Some(i - 1),
                                ..0 => Some(seen + i).filter(|&k| k >= 0),
                                0 => None,
                            })
                            .and_then(|i| u32::try_from(i).ok())
                            .ok_or_else(bad)
                    })
                    .collect::<Result<_, _>>()?;
                for k in 1..idx.len().saturating_sub(1) {
                    f.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok((v, f))
}

/// Vertices and fan-triangulated faces of a PLY mesh.
fn read_ply(path: &Path) -> Result<(Vec<f32>, Vec<[u32; 3]>), RigError> {
    let ply = smalpets_splat::ply::Ply::read(path)
        .map_err(|e| RigError::bad_file(path, crate::pose::oneline(&e)))?;
    let mesh = ply
        .triangle_mesh()
        .map_err(|problem| RigError::bad_file(path, problem))?;
    Ok((mesh.positions.concat(), mesh.triangles))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_faces_with_negative_indices_and_polygons_read_like_positive_ones() {
        let dir = tempfile::tempdir().unwrap();
        let verts = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";
        let write = |name: &str, faces: &str| {
            let p = dir.path().join(name);
            std::fs::write(&p, format!("{verts}{faces}")).unwrap();
            read_obj(&p).unwrap()
        };
        let positive = write("a.obj", "f 1/1 2/2 3/3 4/4\n");
        let negative = write("b.obj", "f -4 -3//1 -2 -1\n");
        assert_eq!(positive, negative);
        assert_eq!(positive.1, [[0, 1, 2], [0, 2, 3]]);
        assert_eq!(positive.0.len(), 12);
        let p = dir.path().join("c.obj");
        std::fs::write(&p, format!("{verts}f -5 1 2\n")).unwrap();
        assert!(read_obj(&p).unwrap_err().to_string().contains("line 5"));
    }
    use npyz::WriterBuilder;

    #[test]
    fn gart_style_pose_arrays_in_json_and_npz_agree() {
        let dir = tempfile::tempdir().unwrap();
        let mut poses = vec![vec![0.0f32; 105]; 3];
        poses[1][3 * 16 + 2] = 0.4;
        poses[2][3 * 16 + 2] = 0.8;
        poses[2][0] = 0.5; // root turns: taken relative to frame 0
        let trans = [[1.0, 2.0, 3.0], [1.5, 2.0, 3.0], [2.0, 2.0, 3.0]];
        let json = dir.path().join("walk.json");
        let nested: Vec<Vec<[f32; 3]>> = poses
            .iter()
            .map(|p| p.chunks(3).map(|c| [c[0], c[1], c[2]]).collect())
            .collect();
        std::fs::write(
            &json,
            serde_json::json!({"fps": 10, "poses": nested, "trans": trans}).to_string(),
        )
        .unwrap();
        let a = PoseSequence::read(&json).unwrap();
        let npz = dir.path().join("walk.npz");
        {
            let mut w = npyz::npz::NpzWriter::create(&npz).unwrap();
            let mut put = |name: &str, shape: &[u64], data: Vec<f32>| {
                w.array::<f32>(name, Default::default())
                    .unwrap()
                    .default_dtype()
                    .shape(shape)
                    .begin_nd()
                    .unwrap()
                    .extend(data)
                    .unwrap();
            };
            put(
                "poses",
                &[3, 35, 3],
                poses.iter().flatten().copied().collect(),
            );
            put("trans", &[3, 3], trans.iter().flatten().copied().collect());
            put("fps", &[1], vec![10.0]);
        }
        let b = PoseSequence::read(&npz).unwrap();
        assert_eq!(a, b);
        assert!((a.duration() - 0.2).abs() < 1e-6);
        let (pose, root) = a.sample(0.15, 35);
        assert!(
            (pose[16].to_scaled_axis().z - 0.6).abs() < 1e-5,
            "halfway between frames 1 and 2"
        );
        assert!((root - Vec3::new(0.75, 0.0, 0.0)).length() < 1e-5);
        assert!(a.sample(0.0, 35).0[0].angle_between(Quat::IDENTITY) < 1e-6);

        let bad = dir.path().join("bad.json");
        std::fs::write(&bad, r#"{"poses": [[0, 0, 0], [0, 0]]}"#).unwrap();
        let e = PoseSequence::read(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.json") && e.contains("frame 1"), "{e}");
    }
}
