//! An input's animation as posed frames, for the page's player when the
//! browser cannot read the input itself (FBX, BVH, mesh sequences, `.gltf`
//! with files beside it): the scene the library reads
//! ([`futurist::scene::open`]), posed by the library ([`Scene::pose`]) at
//! evenly spaced times of one clip, each frame one node of the GLB the
//! library writes ([`MeshFormat::parts_bytes`]), with the frames' times.
//!
//! Guarantees: a frame holds every part that exists at its time
//! ([`Scene::present`]), its surface triangles posed as the techniques pose
//! them (morphs, skins, node animation), in glTF's metres and +Y up; the
//! first frame is at the clip's start and the last at its end. Limits: at
//! most [`MAX_FRAMES`] frames, [`FPS`] a second at most, and at most
//! [`MAX_BYTES`] of GLB (estimated from the scene before any frame is
//! posed: fewer frames when it would pass, refused when one frame would).
//! The player shows the frame nearest a time; it does not interpolate.

use futurist::mesh::TriMesh;
use futurist::mesh::formats::{MeshFormat, Part};
use futurist::scene::Scene;

/// Most frames of one clip.
pub const MAX_FRAMES: usize = 120;

/// Most frames a second of animation.
pub const FPS: f32 = 30.0;

/// Most bytes of the frames' GLB.
pub const MAX_BYTES: u64 = 64 << 20;

/// A clip's posed frames.
pub struct Frames {
    /// The GLB: one node per frame, in time order, under one root.
    pub glb: Vec<u8>,
    /// Each frame's time (seconds, the clip's own).
    pub times: Vec<f32>,
}

/// Bytes of the GLB one frame of `scene` takes at most (positions and
/// normals, 24 bytes a vertex; indices, 12 bytes a triangle).
fn frame_bytes(scene: &Scene) -> u64 {
    let mut bytes = 1024;
    for p in &scene.parts {
        let m = &scene.meshes[p.mesh];
        bytes += 24 * m.positions.len() as u64 + 12 * m.triangles.len() as u64;
    }
    bytes
}

/// The times of the frames of `clip`: its start, its end and evenly
/// between, as many as [`FPS`], [`MAX_FRAMES`] and `budget` frames allow.
fn times_of(scene: &Scene, clip: Option<usize>, budget: u64) -> Vec<f32> {
    let Some(c) = clip.and_then(|k| scene.clips.get(k)) else {
        return vec![0.0];
    };
    let wanted = (c.duration() * FPS).ceil() as usize + 1;
    let n = wanted.min(MAX_FRAMES).min(budget as usize).max(2);
    let step = c.duration() / (n - 1) as f32;
    (0..n)
        .map(|k| {
            if k + 1 == n {
                c.end
            } else {
                c.start + step * k as f32
            }
        })
        .collect()
}

/// Every part of `scene` that exists at `t`, posed, as one mesh whose
/// print-frame coordinates the GLB writer turns back into the scene's
/// metres and +Y up: (x, y, z) m is (1000 x, -1000 z, 1000 y).
fn posed_frame(scene: &Scene, clip: Option<usize>, t: f32) -> TriMesh {
    let pose = scene.pose(clip, t);
    let mut frame = TriMesh::default();
    for (k, part) in scene.parts.iter().enumerate() {
        if !scene.present(k, t) {
            continue;
        }
        let mesh = &scene.meshes[part.mesh];
        let first = frame.positions.len() as u32;
        let posed = scene.posed_points(k, &pose);
        frame.positions.extend(
            posed[..mesh.positions.len()]
                .iter()
                .map(|v| [v.x * 1000.0, -v.z * 1000.0, v.y * 1000.0]),
        );
        frame
            .triangles
            .extend(mesh.triangles.iter().map(|t| t.map(|i| i + first)));
    }
    frame
}

/// The frames of clip `clip` (its index; `None` for a scene without clips:
/// one frame at rest).
///
/// # Errors
/// A clip the scene does not have, or one frame larger than [`MAX_BYTES`].
pub fn frames(scene: &Scene, clip: Option<usize>) -> anyhow::Result<Frames> {
    if let Some(k) = clip
        && k >= scene.clips.len()
    {
        anyhow::bail!("no clip {k}: the input has {}", scene.clips.len());
    }
    let per_frame = frame_bytes(scene);
    if per_frame > MAX_BYTES {
        anyhow::bail!(
            "one posed frame would take {} MB, above the player's {} MB",
            per_frame >> 20,
            MAX_BYTES >> 20
        );
    }
    let times = times_of(scene, clip, MAX_BYTES / per_frame);
    let meshes: Vec<TriMesh> = times.iter().map(|&t| posed_frame(scene, clip, t)).collect();
    let parts: Vec<Part> = meshes
        .iter()
        .enumerate()
        .map(|(k, mesh)| Part {
            name: format!("frame{k}"),
            mesh,
            colour: [200, 196, 186],
        })
        .collect();
    let glb = MeshFormat::Glb.parts_bytes(&parts)?;
    Ok(Frames { glb, times })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CesiumMan's BVH: as many frames as 30 a second give, from the clip's
    /// start to its end, each the library's pose (its bounds in the GLB's
    /// accessors are the posed points').
    #[test]
    fn a_bvh_walk_as_frames() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/CesiumMan/CesiumMan.bvh");
        let options = futurist::sculpt::recipe::Recipe::default()
            .read_options()
            .expect("options");
        let scene = futurist::scene::open(&path, &options).expect("the BVH reads");
        let f = frames(&scene, Some(0)).expect("frames");
        let c = &scene.clips[0];
        let want = ((c.duration() * FPS).ceil() as usize + 1).min(MAX_FRAMES);
        assert_eq!(f.times.len(), want);
        assert_eq!((f.times[0], *f.times.last().unwrap()), (c.start, c.end));
        assert!(f.times.windows(2).all(|w| w[0] < w[1]));
        let m = posed_frame(&scene, Some(0), f.times[3]);
        assert!(m.triangles.len() > 100, "a body is posed");
        let hi = m.positions.iter().fold(f32::MIN, |a, p| a.max(p[2]));
        let pose = scene.pose(Some(0), f.times[3]);
        let mut top = f32::MIN;
        for (k, part) in scene.parts.iter().enumerate() {
            let n = scene.meshes[part.mesh].positions.len();
            top = scene.posed_points(k, &pose)[..n]
                .iter()
                .fold(top, |a, v| a.max(v.y));
        }
        assert!((hi / 1000.0 - top).abs() < 1e-5, "{hi} mm, {top} m");
        assert!(frames(&scene, Some(7)).is_err(), "no clip 7");
    }
}
