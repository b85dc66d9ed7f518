//! A body for a skeleton that has none (BVH): closed, outward meshes that
//! move rigidly with the joints, skinned one joint per vertex.
//!
//! [`Body::Capsules`] (default): a capsule per bone, from a joint to each
//! child (joint or End Site), of radius `limb × bone length` clamped to
//! [`MIN_RADIUS`]`..=`[`MAX_RADIUS`] of the skeleton's size (the longest
//! side of its rest pose's box), so a finger stays printable and a long
//! spine does not swallow the figure; each capsule's rounded ends are
//! whole balls of its radius, so every joint holds a ball as thick as its
//! thickest bone (not meshed again); each root is a torso, a ball of
//! [`TORSO_OVER`] times its thickest bone's radius and at least [`TORSO`]
//! of the size; a joint without a bone of any length is a ball of the
//! smallest radius. [`Body::Sticks`], Marey's figure: rods of [`STICK`] of
//! the size and balls of [`STICK_BALL`] of it at every joint.
//!
//! Each capsule is attached to the joint it starts from (the torso and
//! balls to theirs): one skinned mesh, so the figure is one part, and
//! `--parts joints` splits it into a closed part per joint (its bones).
//! The shells overlap; the solid is their union (the rasteriser's winding
//! number). Tessellation: [`AROUND`] segments around and [`QUARTER`] per
//! quarter of the rounded ends, the radius scaled (by about 1%) so that each
//! polyhedron has its true capsule's or ball's volume; a capsule is
//! `4 × QUARTER × AROUND` triangles and the count is checked against the
//! triangle limit before anything is built.
//! A bone's capsule keeps its rest length: position channels that stretch a
//! bone move its child's capsules, not it.

use glam::{Mat4, Vec3};

use super::open::Body;
use super::repair::{close, weld};
use super::{Influence, Mesh, Node, Skin};
use crate::limits::{self, Limits};

/// Smallest capsule radius, as a fraction of the skeleton's size.
pub const MIN_RADIUS: f32 = 0.015;
/// Largest capsule radius, as a fraction of the skeleton's size.
pub const MAX_RADIUS: f32 = 0.08;
/// A torso's radius over its root's thickest bone.
pub const TORSO_OVER: f32 = 1.5;
/// Smallest torso radius, as a fraction of the skeleton's size.
pub const TORSO: f32 = 0.06;
/// A stick's radius, as a fraction of the skeleton's size.
pub const STICK: f32 = 0.012;
/// A stick figure's joint ball radius, as a fraction of the skeleton's size.
pub const STICK_BALL: f32 = 0.02;
/// Segments around a capsule or ball.
pub const AROUND: usize = 24;
/// Segments over a quarter of a rounded end (from its pole to its equator).
pub const QUARTER: usize = 6;
/// Triangles of one capsule.
pub const CAPSULE_TRIANGLES: usize = 4 * QUARTER * AROUND;
/// Most joints a body holds (a vertex names its joint in 16 bits).
pub const MAX_JOINTS: usize = 1 << 16;

/// A built body.
#[derive(Debug, Clone)]
pub(crate) struct Built {
    pub mesh: Mesh,
    pub skin: Skin,
    /// What was assumed, in words, for [`super::Source::converted`].
    pub words: String,
}

/// One closed shell: a capsule from `a` to `b` (a ball when they are the
/// same point), attached to node `node`.
struct Shell {
    a: Vec3,
    b: Vec3,
    radius: f32,
    node: usize,
}

/// Rest positions of `nodes` in the world (rest rotations are identity and
/// parents come before their children).
pub(crate) fn rest_positions(nodes: &[Node]) -> Vec<Vec3> {
    let mut rest = vec![Vec3::ZERO; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        rest[i] = n.parent.map_or(Vec3::ZERO, |p| rest[p]) + n.translation;
    }
    rest
}

/// The longest side of the box around `points`.
fn size_of(points: &[Vec3]) -> f32 {
    let lo = points.iter().fold(Vec3::INFINITY, |a, &b| a.min(b));
    let hi = points.iter().fold(Vec3::NEG_INFINITY, |a, &b| a.max(b));
    (hi - lo).max_element()
}

/// The body of the skeleton `nodes` (`joint[i]` false for End Sites), as
/// one skinned mesh.
///
/// # Errors
/// A skeleton of no size, more than [`MAX_JOINTS`] joints, or more
/// triangles than `limits` allow; one line each.
pub(crate) fn build(
    nodes: &[Node],
    joint: &[bool],
    body: Body,
    limb: f32,
    limits: &Limits,
) -> Result<Built, String> {
    let rest = rest_positions(nodes);
    let size = size_of(&rest);
    if !(size.is_finite() && size > 0.0) {
        return Err("the skeleton has no size: every OFFSET is zero".into());
    }
    let joints: Vec<usize> = (0..nodes.len()).filter(|&i| joint[i]).collect();
    if joints.len() > MAX_JOINTS {
        return Err(format!(
            "{} joints; a body holds at most {MAX_JOINTS}",
            joints.len()
        ));
    }
    let (shells, words) = shells(nodes, joint, &rest, size, (body, limb));
    let triangles = shells.len().saturating_mul(CAPSULE_TRIANGLES);
    if triangles > limits.triangles {
        let what = format!(
            "the body's {} shells need {triangles} triangles",
            shells.len()
        );
        return Err(limits::exceeded(&what, limits.triangles, "TRIANGLES").to_string());
    }
    let mut slot = vec![0u16; nodes.len()];
    for (k, &j) in joints.iter().enumerate() {
        slot[j] = k as u16;
    }
    let mesh = mesh(&shells, &slot, body);
    let skin = Skin {
        inverse_bind: joints
            .iter()
            .map(|&j| Mat4::from_translation(-rest[j]))
            .collect(),
        joints,
    };
    Ok(Built { mesh, skin, words })
}

/// The shells of the body and what was assumed, in words.
fn shells(
    nodes: &[Node],
    joint: &[bool],
    rest: &[Vec3],
    size: f32,
    (body, limb): (Body, f32),
) -> (Vec<Shell>, String) {
    let (lo, hi) = match body {
        Body::Capsules => (MIN_RADIUS * size, MAX_RADIUS * size),
        Body::Sticks => (STICK * size, STICK * size),
    };
    let mut shells = Vec::new();
    let mut thickest = vec![0.0f32; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        let Some(p) = n.parent else { continue };
        let length = rest[i].distance(rest[p]);
        if length <= size * 1e-6 {
            continue;
        }
        let radius = (limb * length).clamp(lo, hi);
        thickest[p] = thickest[p].max(radius);
        thickest[i] = thickest[i].max(radius);
        shells.push(Shell {
            a: rest[p],
            b: rest[i],
            radius,
            node: p,
        });
    }
    let mut torso = 0.0f32;
    for (i, n) in nodes.iter().enumerate() {
        let radius = match body {
            _ if !joint[i] => continue,
            Body::Capsules if n.parent.is_none() => (TORSO_OVER * thickest[i]).max(TORSO * size),
            Body::Capsules if thickest[i] == 0.0 => lo,
            Body::Capsules => continue,
            Body::Sticks => STICK_BALL * size,
        };
        if n.parent.is_none() {
            torso = torso.max(radius);
        }
        shells.push(Shell {
            a: rest[i],
            b: rest[i],
            radius,
            node: i,
        });
    }
    let words = match body {
        Body::Capsules => format!(
            "body: capsules of `limb` {limb} of each bone's length, radius within {lo:.4}..{hi:.4} \
             (1.5%..8% of the skeleton's size {size:.4}); the root a torso of radius {torso:.4}"
        ),
        Body::Sticks => format!(
            "body: sticks of radius {lo:.4} (1.2% of the skeleton's size {size:.4}), joint balls \
             of radius {:.4}",
            STICK_BALL * size
        ),
    };
    (shells, words)
}

/// The shells as one mesh: each welded on its own (shells overlap and
/// must not share vertices), then closed.
fn mesh(shells: &[Shell], slot: &[u16], body: Body) -> Mesh {
    let mut positions = Vec::new();
    let mut influences = Vec::new();
    let mut triangles = Vec::new();
    let mut input_vertices = 0;
    for s in shells {
        let (points, tris) = capsule(s.a, s.b, s.radius);
        input_vertices += points.len();
        let (reps, remap) = weld(&points);
        let base = positions.len() as u32;
        positions.extend(reps.iter().map(|&r| points[r]));
        let mut joints = [0u16; 8];
        joints[0] = slot[s.node];
        let mut weights = [0.0f32; 8];
        weights[0] = 1.0;
        let inf = Influence {
            joints,
            weights,
            count: 1,
        };
        influences.resize(positions.len(), inf);
        triangles.extend(tris.iter().map(|t| t.map(|i| base + remap[i as usize])));
    }
    let repair = close(input_vertices, positions.len(), &mut triangles);
    Mesh {
        name: match body {
            Body::Capsules => "capsules".into(),
            Body::Sticks => "sticks".into(),
        },
        positions,
        influences,
        targets: Vec::new(),
        default_weights: Vec::new(),
        triangles,
        repair,
    }
}

/// Two unit vectors perpendicular to `d` and to each other, `u × v = d`.
fn basis(d: Vec3) -> (Vec3, Vec3) {
    let helper = if d.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    let u = helper.cross(d).normalize();
    (u, d.cross(u))
}

/// The factor on the radius that gives the tessellated capsule of radius
/// `r` and length `l` the true capsule's volume. The polyhedron is two
/// halves of the tessellated ball and a prism over an `AROUND`-gon between
/// them; each band of the ball between two rings is a frustum of that
/// polygon, so its volume is exact: `V(k) = k³ r³ B + k² r² l A` (`A` the
/// unit polygon's area, `B` the unit ball polyhedron's volume), increasing
/// in `k`, solved by Newton's method from 1.
fn volume_scale(r: f64, l: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI, TAU};
    let n = AROUND as f64;
    let area = n / 2.0 * (TAU / n).sin();
    let ring = |j: usize| FRAC_PI_2 * j as f64 / QUARTER as f64;
    let ball: f64 = (0..2 * QUARTER)
        .map(|j| {
            let (p, q) = (ring(j), ring(j + 1));
            let (a, b) = (p.sin(), q.sin());
            (p.cos() - q.cos()) / 3.0 * area * (a * a + b * b + a * b)
        })
        .sum();
    let exact = 4.0 / 3.0 * PI * r.powi(3) + PI * r * r * l;
    let mut k = 1.0f64;
    for _ in 0..30 {
        let v = k.powi(3) * r.powi(3) * ball + k * k * r * r * l * area - exact;
        let dv = 3.0 * k * k * r.powi(3) * ball + 2.0 * k * r * r * l * area;
        k -= v / dv;
    }
    k
}

/// A closed, outward capsule from `a` to `b` of radius `r` (a ball when
/// `a == b`): the points and the triangles over them.
pub(crate) fn capsule(a: Vec3, b: Vec3, r: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    use std::f64::consts::{FRAC_PI_2, TAU};
    let n = AROUND;
    let r = f64::from(r);
    let r = r * volume_scale(r, f64::from(a.distance(b)));
    let ball = a == b;
    let d = if ball { Vec3::Y } else { (b - a).normalize() };
    let (u, v) = basis(d);
    // Rings from the pole at `a` to the pole at `b`: (centre, ring radius).
    let mut rings: Vec<(Vec3, f64)> = Vec::new();
    for i in 1..=QUARTER {
        let phi = FRAC_PI_2 * i as f64 / QUARTER as f64;
        rings.push((a - d * (r * phi.cos()) as f32, r * phi.sin()));
    }
    let top = if ball { QUARTER - 1 } else { QUARTER };
    for i in (1..=top).rev() {
        let phi = FRAC_PI_2 * i as f64 / QUARTER as f64;
        rings.push((b + d * (r * phi.cos()) as f32, r * phi.sin()));
    }
    let mut points = vec![a - d * r as f32];
    for &(c, rr) in &rings {
        for t in 0..n {
            let theta = TAU * t as f64 / n as f64;
            let (s, co) = theta.sin_cos();
            points.push(c + u * (rr * co) as f32 + v * (rr * s) as f32);
        }
    }
    points.push(b + d * r as f32);
    let last = (points.len() - 1) as u32;
    let at = |ring: usize, t: usize| (1 + ring * n + t % n) as u32;
    let mut tris = Vec::with_capacity(2 * n * rings.len());
    for t in 0..n {
        tris.push([0, at(0, t + 1), at(0, t)]);
        for ring in 0..rings.len() - 1 {
            tris.push([at(ring, t), at(ring, t + 1), at(ring + 1, t)]);
            tris.push([at(ring, t + 1), at(ring + 1, t + 1), at(ring + 1, t)]);
        }
        tris.push([last, at(rings.len() - 1, t), at(rings.len() - 1, t + 1)]);
    }
    (points, tris)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signed volume of a closed triangle mesh.
    fn volume(p: &[Vec3], t: &[[u32; 3]]) -> f64 {
        t.iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| p[i as usize].as_dvec3());
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// A node at `t` from `parent`.
    fn node(parent: Option<usize>, t: Vec3) -> Node {
        Node {
            name: String::new(),
            translation: t,
            rotation: glam::Quat::IDENTITY,
            scale: Vec3::ONE,
            parent,
            children: Vec::new(),
            weights: None,
        }
    }

    #[test]
    fn radii_are_clamped_to_the_skeleton_size() {
        // A long bone (1), a tiny one (0.001) at its end, a middle one (0.2); size 1.001.
        let nodes = vec![
            node(None, Vec3::ZERO),
            node(Some(0), Vec3::Y),
            node(Some(1), Vec3::Y * 0.001),
            node(Some(0), Vec3::X * 0.2),
        ];
        let joint = [true, true, false, false];
        let rest = rest_positions(&nodes);
        let size = 1.001f32;
        let (capsules, _) = shells(&nodes, &joint, &rest, size, (Body::Capsules, 0.15));
        let radii: Vec<f32> = capsules.iter().map(|s| s.radius).collect();
        let torso = (TORSO_OVER * MAX_RADIUS * size).max(TORSO * size);
        let expect = [MAX_RADIUS * size, MIN_RADIUS * size, 0.03, torso];
        assert_eq!(radii.len(), expect.len(), "{radii:?}");
        for (r, e) in radii.iter().zip(expect) {
            assert!((r - e).abs() < 1e-6, "{radii:?} vs {expect:?}");
        }
        // Sticks: one radius, a ball at each joint (the root and the joint at 1).
        let (sticks, _) = shells(&nodes, &joint, &rest, size, (Body::Sticks, 0.15));
        let balls = sticks.iter().filter(|s| s.a == s.b).count();
        assert_eq!((sticks.len(), balls), (5, 2));
        assert!(
            sticks
                .iter()
                .all(|s| s.a == s.b || s.radius == STICK * size)
        );
    }

    #[test]
    fn capsules_and_balls_are_closed_outward_and_of_their_volume() {
        use std::f64::consts::PI;
        let cases = [
            (Vec3::ZERO, Vec3::new(0.3, -0.2, 1.0), 0.1f32),
            (Vec3::new(1.0, 2.0, 3.0), Vec3::new(1.0, 2.0, 3.5), 0.02),
            (Vec3::ZERO, Vec3::X, 0.2),
            (Vec3::ONE, Vec3::ONE, 0.25),
        ];
        for (a, b, r) in cases {
            let (p, t) = capsule(a, b, r);
            let ball = a == b;
            let expect = if ball {
                2 * AROUND * (2 * QUARTER - 1)
            } else {
                CAPSULE_TRIANGLES
            };
            assert_eq!(t.len(), expect);
            let mut tris = t.clone();
            let repair = close(p.len(), p.len(), &mut tris);
            assert!(repair.was_closed() && tris.len() == t.len(), "{repair:?}");
            let (r, l) = (f64::from(r), f64::from(a.distance(b)));
            let exact = 4.0 / 3.0 * PI * r.powi(3) + PI * r * r * l;
            let rel = (volume(&p, &t) - exact) / exact;
            assert!(rel.abs() < 1e-4, "{a} {b} {r}: {rel}");
        }
    }
}
