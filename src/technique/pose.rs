//! Posing shared by the techniques that stamp whole parts: parts posed at
//! stamp times, mapped into the print frame and made into solids, and the
//! paths parts follow between their stamps (for bridging).

use glam::Vec3;

use super::{Input, Stamp, StampReport};
use crate::compose::Solid;
use crate::frame::Frame;

/// Every stamp's part posed at its time (world space; surface vertices
/// first, then the hole-filling points), in parallel, one pose per time.
pub fn pose_stamps(input: &Input, stamps: &[Stamp]) -> Vec<Vec<Vec3>> {
    let wanted: Vec<(usize, f32)> = stamps.iter().map(|st| (st.part, st.time)).collect();
    input.scene.posed_many(input.clip, &wanted)
}

/// Stamps of every part at `n + 1` equally spaced times over the range
/// (what a frame is fitted to when the stamps are not known yet), but for
/// parts that do not exist at a time ([`crate::scene::Scene::present`]).
pub fn probe_stamps(input: &Input, n: usize) -> Vec<Stamp> {
    let (r, scene) = (input.range, input.scene);
    (0..=n)
        .flat_map(|i| {
            let time = r.from + (r.to - r.from) * i as f32 / n.max(1) as f32;
            (0..scene.parts.len())
                .filter(move |&part| scene.present(part, time))
                .map(move |part| Stamp { part, time })
        })
        .collect()
}

/// The surface vertices of `part` at time `t`, in the print frame.
pub fn surface(input: &Input, frame: &Frame, part: usize, t: f32) -> Vec<Vec3> {
    let scene = input.scene;
    let n = scene.meshes[scene.parts[part].mesh].positions.len();
    let pts = scene.posed_points(part, &scene.pose(input.clip, t));
    pts[..n].iter().map(|&p| frame.apply(p)).collect()
}

/// Posed stamps in the print frame as solids (closed parts with their fills,
/// open ones as shells), with their report entries.
pub fn solids_from_posed(
    input: &Input,
    stamps: &[Stamp],
    posed: &[Vec<Vec3>],
    frame: &Frame,
) -> (Vec<Solid>, Vec<StampReport>) {
    let scene = input.scene;
    let reports = stamps
        .iter()
        .zip(posed)
        .map(|(st, pts)| {
            let n = scene.meshes[scene.parts[st.part].mesh].positions.len();
            let centre = pts[..n].iter().map(|&p| frame.apply(p)).sum::<Vec3>() / n as f32;
            StampReport {
                part: st.part,
                part_name: scene.parts[st.part].name.clone(),
                time: st.time,
                centre_mm: centre.to_array(),
            }
        })
        .collect();
    let solids = stamps
        .iter()
        .zip(posed)
        .map(|(st, pts)| {
            let mesh = &scene.meshes[scene.parts[st.part].mesh];
            let shell = input.shell_part[st.part];
            let n = if shell {
                mesh.positions.len()
            } else {
                pts.len()
            };
            let triangles: Vec<u32> = if shell {
                mesh.triangles.iter().flatten().copied().collect()
            } else {
                mesh.solid_triangles().flatten().collect()
            };
            Solid {
                points: pts[..n]
                    .iter()
                    .flat_map(|&p| frame.apply(p).to_array())
                    .collect(),
                triangles,
                closed: !shell,
                rounding: 0.0,
                swept: false,
            }
        })
        .collect();
    (solids, reports)
}

/// What bridging tubes follow between consecutive copies of a part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BridgeFrom {
    /// The path of each part's centre (the thesis's pointer to motion lines).
    #[default]
    Centre,
    /// The paths of points on each part's surface: the points furthest
    /// ahead and behind along its motion, and its lowest point.
    Surface,
}

/// The sorted, distinct times at which each of `parts` parts is stamped.
fn times_by_part(stamps: &[Stamp], parts: usize) -> Vec<Vec<f32>> {
    let mut times = vec![Vec::new(); parts];
    for st in stamps {
        times[st.part].push(st.time);
    }
    for t in &mut times {
        t.sort_by(f32::total_cmp);
        t.dedup();
    }
    times
}

/// The surface vertices whose paths the tubes of a part follow, from its
/// surface `p0` at its first stamp and `p1` at its last (print frame): the
/// furthest ahead and behind along its overall motion, and the lowest.
fn tracked_vertices(p0: &[Vec3], p1: &[Vec3]) -> Vec<usize> {
    let mean = |v: &[Vec3]| v.iter().copied().sum::<Vec3>() / v.len().max(1) as f32;
    let dir = (mean(p1) - mean(p0)).normalize_or(Vec3::X);
    let by = |f: &dyn Fn(Vec3) -> f32| {
        (0..p0.len())
            .max_by(|&i, &j| f(p0[i]).total_cmp(&f(p0[j])))
            .unwrap_or(0)
    };
    let mut v = vec![by(&|p| p.dot(dir)), by(&|p| -p.dot(dir)), by(&|p| -p.z)];
    v.dedup();
    v
}

/// Each `(part, time)` of `wanted` as its surface vertices in the print
/// frame, given to `f` with the part; posed once per distinct time.
fn map_surfaces<T: Send>(
    input: &Input,
    frame: &Frame,
    wanted: &[(usize, f32)],
    f: impl Fn(usize, &[Vec3]) -> T + Sync,
) -> Vec<T> {
    let scene = input.scene;
    scene.map_posed(input.clip, wanted, |k, pts| {
        let part = wanted[k].0;
        let n = scene.meshes[scene.parts[part].mesh].positions.len();
        let surface: Vec<Vec3> = pts[..n].iter().map(|&p| frame.apply(p)).collect();
        f(part, &surface)
    })
}

/// Per part, the vertices its tubes follow: none for [`BridgeFrom::Centre`]
/// (the centre is followed), else [`tracked_vertices`].
fn tracks(input: &Input, frame: &Frame, times: &[Vec<f32>], from: BridgeFrom) -> Vec<Vec<usize>> {
    if from == BridgeFrom::Centre {
        return vec![Vec::new(); times.len()];
    }
    let ends: Vec<(usize, f32)> = times
        .iter()
        .enumerate()
        .filter_map(|(p, t)| Some([(p, *t.first()?), (p, *t.last()?)]))
        .flatten()
        .collect();
    let surfaces = map_surfaces(input, frame, &ends, |_, s| s.to_vec());
    let mut out = vec![Vec::new(); times.len()];
    for (k, pair) in surfaces.chunks_exact(2).enumerate() {
        out[ends[2 * k].0] = tracked_vertices(&pair[0], &pair[1]);
    }
    out
}

/// The paths (print mm) each part follows between its consecutive stamps,
/// 24 segments per interval: its centre's, or three surface points'. Every
/// sample is posed with the others of its time, once.
pub fn motion_paths(
    input: &Input,
    stamps: &[Stamp],
    frame: &Frame,
    from: BridgeFrom,
) -> Vec<Vec<Vec3>> {
    let times = times_by_part(stamps, input.scene.parts.len());
    let tracked = tracks(input, frame, &times, from);
    let mut wanted = Vec::new();
    for (part, t) in times.iter().enumerate() {
        for w in t.windows(2) {
            wanted.extend((0..=24).map(|k| (part, w[0] + (w[1] - w[0]) * k as f32 / 24.0)));
        }
    }
    let points = map_surfaces(input, frame, &wanted, |part, pts| match from {
        BridgeFrom::Centre => vec![pts.iter().copied().sum::<Vec3>() / pts.len().max(1) as f32],
        BridgeFrom::Surface => tracked[part].iter().map(|&i| pts[i]).collect(),
    });
    let mut out = Vec::new();
    for samples in points.chunks_exact(25) {
        for track in 0..samples[0].len() {
            out.push(samples.iter().map(|s| s[track]).collect());
        }
    }
    out
}
