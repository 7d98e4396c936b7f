//! glTF 2.0 (.gltf + .bin + images, .glb) through the `gltf` crate.
//!
//! The scene graph is flattened: every mesh instance is transformed by its node's world
//! matrix, or — for skinned meshes, whose node transform glTF ignores — by
//! Σ weight · (joint world matrix × inverse bind matrix). Joint world matrices come from
//! the nodes' rest TRS, or from the chosen animation sampled at `frame / 30` s. Morph
//! targets are applied with the node's (or mesh's, or animated) weights.
//! `KHR_texture_transform` is baked into the UVs.

use std::collections::HashMap;
use std::path::Path;

use ::gltf::animation::util::ReadOutputs;
use ::gltf::animation::{Interpolation, Property};
use ::gltf::image::Format;
use ::gltf::mesh::Mode;
use glam::{Mat4, Quat, Vec2, Vec3, Vec4};

use super::gltf_guards;
use super::{
    ANIMATION_FPS, AnimationInfo, AssetContent, AssetFormat, AssetStats, ImportOptions, SkinInfo,
};
use crate::error::ViewsError;
use crate::mesh::{Material, Mesh, Primitive};
use crate::texture::{Texture, Wrap};

/// A node's local transform, kept split so animation channels can replace one part.
#[derive(Debug, Clone)]
struct NodePose {
    translation: Vec3,
    rotation: Quat,
    scale: Vec3,
    morph_weights: Option<Vec<f32>>,
}

impl NodePose {
    fn matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// Reads the glTF at `path` in named steps: refuse what would exhaust memory, import,
/// check the accessors, count what it holds ([`stats_of`]), pose its nodes (rest or
/// animated: [`node_poses`]) and flatten every mesh instance into one mesh
/// ([`flatten`]).
pub(super) fn load(
    path: &Path,
    opts: &ImportOptions,
) -> Result<(AssetContent, AssetStats), ViewsError> {
    gltf_guards::refuse_before_import(path)?;
    let (doc, buffers, images) = ::gltf::import(path).map_err(|source| ViewsError::Gltf {
        path: path.to_path_buf(),
        source,
    })?;
    gltf_guards::check_accessors(&doc, &buffers, path)?;
    let mut stats = stats_of(&doc, &buffers);
    let poses = node_poses(&doc, &buffers, opts, path)?;
    let mut mesh = flatten(&doc, &buffers, &images, &poses, path)?;
    whiten_black_vertex_coloured(&mut mesh);
    stats.count_mesh(&mesh);
    Ok((AssetContent::Mesh(mesh), stats))
}

/// What the file holds: meshes, nodes, skins, animations.
fn stats_of(doc: &::gltf::Document, buffers: &[::gltf::buffer::Data]) -> AssetStats {
    let mut stats = AssetStats::new(AssetFormat::Gltf);
    stats.meshes = doc.meshes().count();
    stats.nodes = doc.nodes().count();
    stats.skins = doc
        .skins()
        .map(|s| SkinInfo {
            name: s.name().unwrap_or("").to_string(),
            joints: s.joints().count(),
        })
        .collect();
    stats.animations = doc
        .animations()
        .map(|a| AnimationInfo {
            name: animation_name(&a),
            duration_secs: animation_duration(&a, buffers),
        })
        .collect();
    stats
}

/// Every node's local transform: its rest TRS, or the chosen animation sampled at
/// `opts.frame / 30` s.
fn node_poses(
    doc: &::gltf::Document,
    buffers: &[::gltf::buffer::Data],
    opts: &ImportOptions,
    path: &Path,
) -> Result<Vec<NodePose>, ViewsError> {
    let mut poses: Vec<NodePose> = doc
        .nodes()
        .map(|n| {
            let (t, r, s) = n.transform().decomposed();
            NodePose {
                translation: Vec3::from(t),
                rotation: Quat::from_array(r).normalize(),
                scale: Vec3::from(s),
                morph_weights: n.weights().map(<[f32]>::to_vec),
            }
        })
        .collect();
    if let Some(frame) = opts.frame {
        let anim = pick_animation(doc, opts.animation.as_deref()).ok_or_else(|| {
            ViewsError::malformed(
                path,
                match &opts.animation {
                    Some(a) => {
                        format!("it has no animation named or numbered {a:?} to pose at --frame")
                    }
                    None => "it has no animation to pose at --frame".to_string(),
                },
            )
        })?;
        let dur = animation_duration(&anim, buffers);
        let t = frame as f32 / ANIMATION_FPS;
        let t = if dur > 0.0 { t % dur } else { 0.0 };
        for ch in anim.channels() {
            sample_channel(&ch, t, buffers, &mut poses[ch.target().node().index()]);
        }
    }
    Ok(poses)
}

/// Every mesh instance of the scene in world space, in one mesh: skinned meshes through
/// their joints, the others through their node's world matrix.
fn flatten(
    doc: &::gltf::Document,
    buffers: &[::gltf::buffer::Data],
    images: &[::gltf::image::Data],
    poses: &[NodePose],
    path: &Path,
) -> Result<Mesh, ViewsError> {
    let get = data(buffers);
    let world = world_matrices(doc, poses);
    let mut mesh = Mesh::default();
    let mut materials = MaterialTable::default();
    for node in scene_nodes(doc) {
        let Some(gmesh) = node.mesh() else { continue };
        let joint_mats: Option<Vec<Mat4>> = node.skin().map(|skin| {
            let reader = skin.reader(&get);
            let ibms: Vec<Mat4> = reader
                .read_inverse_bind_matrices()
                .map(|it| it.map(|m| Mat4::from_cols_array_2d(&m)).collect())
                .unwrap_or_default();
            skin.joints()
                .enumerate()
                .map(|(k, j)| world[j.index()] * ibms.get(k).copied().unwrap_or(Mat4::IDENTITY))
                .collect()
        });
        let morph_weights = poses[node.index()]
            .morph_weights
            .clone()
            .or_else(|| gmesh.weights().map(<[f32]>::to_vec))
            .unwrap_or_default();
        for gprim in gmesh.primitives() {
            let Some(tris) = triangles_of(&gprim, buffers) else {
                continue;
            };
            let reader = gprim.reader(&get);
            let Some(pos) = reader.read_positions() else {
                continue;
            };
            let mut positions: Vec<Vec3> = pos.map(Vec3::from).collect();
            for (k, target) in reader.read_morph_targets().enumerate() {
                let w = morph_weights.get(k).copied().unwrap_or(0.0);
                if let (Some(deltas), true) = (target.0, w != 0.0) {
                    for (p, d) in positions.iter_mut().zip(deltas) {
                        *p += w * Vec3::from(d);
                    }
                }
            }
            let skinned = joint_mats.as_ref().and_then(|jm| {
                let joints: Vec<[u16; 4]> = reader.read_joints(0)?.into_u16().collect();
                let weights: Vec<[f32; 4]> = reader.read_weights(0)?.into_f32().collect();
                Some((jm, joints, weights))
            });
            match skinned {
                Some((jm, joints, weights)) => {
                    skin_positions(path, &mut positions, jm, &joints, &weights)?
                }
                None => {
                    let m = world[node.index()];
                    positions
                        .iter_mut()
                        .for_each(|p| *p = m.transform_point3(*p));
                }
            }
            let gmat = gprim.material();
            let material = materials.index(&gmat, images, &mut mesh, path)?;
            let uvs = base_colour_uvs(&gmat, &reader);
            let colors: Option<Vec<Vec4>> = reader
                .read_colors(0)
                .map(|c| c.into_rgba_f32().map(Vec4::from).collect());
            mesh.primitives.push(Primitive {
                positions,
                uvs,
                colors,
                triangles: tris,
                material,
            });
        }
    }
    mesh.materials = materials.materials;
    Ok(mesh)
}

/// The UVs of a primitive's base colour texture, `KHR_texture_transform` baked in.
fn base_colour_uvs<'a, 's, F>(
    gmat: &::gltf::Material<'a>,
    reader: &::gltf::mesh::Reader<'a, 's, F>,
) -> Option<Vec<Vec2>>
where
    F: Clone + Fn(::gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    let info = gmat.pbr_metallic_roughness().base_color_texture()?;
    let tt = info.texture_transform();
    let set = tt
        .as_ref()
        .and_then(|t| t.tex_coord())
        .unwrap_or(info.tex_coord());
    let uvs = reader.read_tex_coords(set)?.into_f32().map(Vec2::from);
    Some(match tt {
        Some(t) => {
            let (o, s, r) = (Vec2::from(t.offset()), Vec2::from(t.scale()), t.rotation());
            let (sin, cos) = r.sin_cos();
            uvs.map(|uv| {
                let v = uv * s;
                Vec2::new(cos * v.x - sin * v.y, sin * v.x + cos * v.y) + o
            })
            .collect()
        }
        None => uvs.collect(),
    })
}

/// Some exporters (the three.js horse) store the colour only in COLOR_0 and leave a
/// black `baseColorFactor`, which the spec multiplies to black. Viewers show the vertex
/// colours, and so do we: such primitives get a copy of their material with a white factor.
fn whiten_black_vertex_coloured(mesh: &mut Mesh) {
    let mut white_copy: HashMap<usize, usize> = HashMap::new();
    for p in &mut mesh.primitives {
        let m = &mesh.materials[p.material];
        if p.colors.is_none() || m.texture.is_some() || m.base_color.truncate() != Vec3::ZERO {
            continue;
        }
        p.material = *white_copy.entry(p.material).or_insert_with(|| {
            let mut w = mesh.materials[p.material].clone();
            w.base_color = Vec3::ONE.extend(w.base_color.w);
            mesh.materials.push(w);
            mesh.materials.len() - 1
        });
    }
}

fn animation_name(a: &::gltf::Animation) -> String {
    a.name()
        .map(str::to_string)
        .unwrap_or_else(|| format!("animation {}", a.index()))
}

fn pick_animation<'a>(
    doc: &'a ::gltf::Document,
    which: Option<&str>,
) -> Option<::gltf::Animation<'a>> {
    match which {
        None => doc.animations().next(),
        Some(w) => doc.animations().find(|a| a.name() == Some(w)).or_else(|| {
            w.parse::<usize>()
                .ok()
                .and_then(|i| doc.animations().nth(i))
        }),
    }
}

/// The buffer lookup the `gltf` readers take.
fn data<'s>(
    buffers: &'s [::gltf::buffer::Data],
) -> impl Fn(::gltf::Buffer<'_>) -> Option<&'s [u8]> + Clone + 's {
    move |b| buffers.get(b.index()).map(|d| d.0.as_slice())
}

fn animation_duration(a: &::gltf::Animation, buffers: &[::gltf::buffer::Data]) -> f32 {
    a.channels()
        .filter_map(|ch| ch.reader(data(buffers)).read_inputs())
        .flat_map(|it| it.last())
        .fold(0.0, f32::max)
}

/// Overwrites the channel's property in `pose` with its value at time `t`.
/// Linear and step samplers are exact; cubic-spline keyframe values are linearly
/// interpolated (their tangents ignored), which is close at 30 fps.
fn sample_channel(
    ch: &::gltf::animation::Channel,
    t: f32,
    buffers: &[::gltf::buffer::Data],
    pose: &mut NodePose,
) {
    let reader = ch.reader(data(buffers));
    let (Some(inputs), Some(outputs)) = (reader.read_inputs(), reader.read_outputs()) else {
        return;
    };
    let times: Vec<f32> = inputs.collect();
    if times.is_empty() {
        return;
    }
    let interp = ch.sampler().interpolation();
    // Key index k and blend factor toward k + 1.
    let k = times.partition_point(|&x| x <= t).saturating_sub(1);
    let frac = if k + 1 < times.len() && times[k + 1] > times[k] && t > times[k] {
        ((t - times[k]) / (times[k + 1] - times[k])).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let frac = if interp == Interpolation::Step {
        0.0
    } else {
        frac
    };
    let k1 = (k + 1).min(times.len() - 1);
    // Cubic-spline outputs hold (in-tangent, value, out-tangent) per key.
    let pick = |v: &[Vec4], i: usize| -> Vec4 {
        if interp == Interpolation::CubicSpline {
            v[3 * i + 1]
        } else {
            v[i]
        }
    };
    let per_key = |n: usize| {
        if interp == Interpolation::CubicSpline {
            3 * n
        } else {
            n
        }
    };
    match outputs {
        ReadOutputs::Translations(it) | ReadOutputs::Scales(it)
            if matches!(
                ch.target().property(),
                Property::Translation | Property::Scale
            ) =>
        {
            let v: Vec<Vec4> = it.map(|x| Vec3::from(x).extend(0.0)).collect();
            if v.len() < per_key(times.len()) {
                return;
            }
            let x = pick(&v, k).lerp(pick(&v, k1), frac).truncate();
            if ch.target().property() == Property::Translation {
                pose.translation = x;
            } else {
                pose.scale = x;
            }
        }
        ReadOutputs::Rotations(it) => {
            let v: Vec<Vec4> = it.into_f32().map(Vec4::from).collect();
            if v.len() < per_key(times.len()) {
                return;
            }
            let a = Quat::from_vec4(pick(&v, k)).normalize();
            let b = Quat::from_vec4(pick(&v, k1)).normalize();
            pose.rotation = a.slerp(b, frac).normalize();
        }
        ReadOutputs::MorphTargetWeights(it) => {
            let w: Vec<f32> = it.into_f32().collect();
            let n = w.len() / per_key(times.len()).max(1);
            if n == 0 {
                return;
            }
            let key = |i: usize| {
                let row = if interp == Interpolation::CubicSpline {
                    3 * i + 1
                } else {
                    i
                };
                &w[row * n..row * n + n]
            };
            let (a, b) = (key(k), key(k1));
            pose.morph_weights = Some(a.iter().zip(b).map(|(x, y)| x + (y - x) * frac).collect());
        }
        _ => {}
    }
}

/// World matrices of every node: parents before children, roots at nodes without a parent.
fn world_matrices(doc: &::gltf::Document, poses: &[NodePose]) -> Vec<Mat4> {
    let n = poses.len();
    let mut parent = vec![None; n];
    for node in doc.nodes() {
        for c in node.children() {
            parent[c.index()] = Some(node.index());
        }
    }
    let mut world: Vec<Option<Mat4>> = vec![None; n];
    for i in 0..n {
        // Walk up to the first node with a known world matrix (or a root), then down.
        let mut chain = vec![i];
        while let Some(p) = parent[*chain.last().unwrap()] {
            if world[p].is_some() || chain.len() > n {
                break;
            }
            chain.push(p);
        }
        for &j in chain.iter().rev() {
            if world[j].is_none() {
                let up = parent[j].and_then(|p| world[p]).unwrap_or(Mat4::IDENTITY);
                world[j] = Some(up * poses[j].matrix());
            }
        }
    }
    world
        .into_iter()
        .map(|m| m.unwrap_or(Mat4::IDENTITY))
        .collect()
}

/// The nodes of the default scene (or the first; or, without scenes, every node),
/// each once, parents before children.
fn scene_nodes(doc: &::gltf::Document) -> Vec<::gltf::Node<'_>> {
    let roots: Vec<::gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => return doc.nodes().collect(),
    };
    let mut seen = vec![false; doc.nodes().count()];
    let mut out = Vec::new();
    let mut stack = roots;
    while let Some(n) = stack.pop() {
        if std::mem::replace(&mut seen[n.index()], true) {
            continue;
        }
        stack.extend(n.children());
        out.push(n);
    }
    out
}

/// Triangle list of a primitive (lists, strips and fans); None for points and lines.
fn triangles_of(p: &::gltf::Primitive, buffers: &[::gltf::buffer::Data]) -> Option<Vec<[u32; 3]>> {
    let reader = p.reader(data(buffers));
    let n = p.get(&::gltf::Semantic::Positions)?.count() as u32;
    let idx: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..n).collect(),
    };
    let tris = match p.mode() {
        Mode::Triangles => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (2..idx.len())
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i - 2], idx[i - 1], idx[i]]
                } else {
                    [idx[i - 1], idx[i - 2], idx[i]]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..idx.len())
            .map(|i| [idx[0], idx[i - 1], idx[i]])
            .collect(),
        _ => return None,
    };
    Some(tris)
}

fn skin_positions(
    path: &Path,
    positions: &mut [Vec3],
    joint_mats: &[Mat4],
    joints: &[[u16; 4]],
    weights: &[[f32; 4]],
) -> Result<(), ViewsError> {
    if joints.len() != positions.len() || weights.len() != positions.len() {
        return Err(ViewsError::malformed(
            path,
            "JOINTS_0/WEIGHTS_0 do not match the vertex count",
        ));
    }
    for ((p, j), w) in positions.iter_mut().zip(joints).zip(weights) {
        let total: f32 = w.iter().sum();
        if total <= 0.0 {
            continue;
        }
        let mut m = Mat4::ZERO;
        for k in 0..4 {
            if w[k] != 0.0 {
                let jm = joint_mats.get(j[k] as usize).ok_or_else(|| {
                    ViewsError::malformed(
                        path,
                        format!(
                            "a vertex refers to joint {} of a {}-joint skin",
                            j[k],
                            joint_mats.len()
                        ),
                    )
                })?;
                m += *jm * (w[k] / total);
            }
        }
        *p = m.transform_point3(*p);
    }
    Ok(())
}

/// glTF materials and textures → the mesh's, each converted once.
#[derive(Default)]
struct MaterialTable {
    materials: Vec<Material>,
    by_gltf: HashMap<Option<usize>, usize>,
    textures_by_gltf: HashMap<usize, usize>,
}

impl MaterialTable {
    fn index(
        &mut self,
        m: &::gltf::Material,
        images: &[::gltf::image::Data],
        mesh: &mut Mesh,
        path: &Path,
    ) -> Result<usize, ViewsError> {
        if let Some(&i) = self.by_gltf.get(&m.index()) {
            return Ok(i);
        }
        let pbr = m.pbr_metallic_roughness();
        let texture = match pbr.base_color_texture() {
            Some(info) => {
                let tex = info.texture();
                match self.textures_by_gltf.get(&tex.index()) {
                    Some(&t) => Some(t),
                    None => {
                        let data = images.get(tex.source().index()).ok_or_else(|| {
                            ViewsError::malformed(
                                path,
                                format!("texture {} has no image", tex.index()),
                            )
                        })?;
                        let s = tex.sampler();
                        let t = Texture::from_srgba8(
                            data.width,
                            data.height,
                            &to_rgba8(data),
                            wrap(s.wrap_s()),
                            wrap(s.wrap_t()),
                        );
                        mesh.textures.push(t);
                        self.textures_by_gltf
                            .insert(tex.index(), mesh.textures.len() - 1);
                        Some(mesh.textures.len() - 1)
                    }
                }
            }
            None => None,
        };
        self.materials.push(Material {
            base_color: Vec4::from(pbr.base_color_factor()),
            texture,
            name: m.name().map(str::to_string),
        });
        let i = self.materials.len() - 1;
        self.by_gltf.insert(m.index(), i);
        Ok(i)
    }
}

fn wrap(w: ::gltf::texture::WrappingMode) -> Wrap {
    match w {
        ::gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        ::gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        ::gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
    }
}

/// Decoded glTF image pixels → RGBA8 (16-bit and float channels scaled to bytes).
fn to_rgba8(d: &::gltf::image::Data) -> Vec<u8> {
    let px = &d.pixels;
    let u16s = || {
        px.chunks_exact(2)
            .map(|b| (u16::from_ne_bytes([b[0], b[1]]) >> 8) as u8)
    };
    let f32s = || {
        px.chunks_exact(4).map(|b| {
            (f32::from_ne_bytes([b[0], b[1], b[2], b[3]]).clamp(0.0, 1.0) * 255.0 + 0.5) as u8
        })
    };
    let expand = |c: Vec<u8>, n: usize| -> Vec<u8> {
        c.chunks_exact(n)
            .flat_map(|p| match n {
                1 => [p[0], p[0], p[0], 255],
                2 => [p[0], p[0], p[0], p[1]],
                3 => [p[0], p[1], p[2], 255],
                _ => [p[0], p[1], p[2], p[3]],
            })
            .collect()
    };
    match d.format {
        Format::R8 => expand(px.clone(), 1),
        Format::R8G8 => expand(px.clone(), 2),
        Format::R8G8B8 => expand(px.clone(), 3),
        Format::R8G8B8A8 => px.clone(),
        Format::R16 => expand(u16s().collect(), 1),
        Format::R16G16 => expand(u16s().collect(), 2),
        Format::R16G16B16 => expand(u16s().collect(), 3),
        Format::R16G16B16A16 => expand(u16s().collect(), 4),
        Format::R32G32B32FLOAT => expand(f32s().collect(), 3),
        Format::R32G32B32A32FLOAT => expand(f32s().collect(), 4),
    }
}
