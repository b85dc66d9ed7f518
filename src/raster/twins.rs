//! Brute-force twins of the rasteriser's fast paths, for the tests only:
//! what each fast path claims, checked voxel for voxel against a reference
//! simple enough to read at a glance.
//!
//! - **inside**: the signed count of a ray's crossings (+1 leaving through
//!   a face, -1 entering), from the voxel centre along three fixed
//!   directions off every axis and diagonal, the majority kept: the winding
//!   number of a closed mesh, whose parity is the usual ray test for a
//!   simple one, and whose sign is the union of overlapping ones;
//! - **distance**: the least distance to every triangle, each measured by
//!   its own plain formula (the plane where the point projects inside the
//!   triangle, else the nearest edge);
//! - **propagation**: the layers grown over the whole grid, one voxel at a
//!   time, every candidate measured (no bit maps, pieces or bounds).
//!
//! The meshes: seeded bumpy balls (closed, concave in places), boxes turned
//! at random, two overlapping solids, and the bundled models' meshes (rest
//! pose, holes filled) at a coarse resolution.
//!
//! What is compared: the sides everywhere, exactly; the band distances
//! exactly (to [`EXACT`]) within a voxel of the surface, and at least the
//! nearest triangle's past it; the propagation bit for bit against the
//! reference's layers, and against the nearest triangle within [`CARRIED`];
//! the tiled level set voxel for voxel against one tile, and against the
//! reference within [`BAND`] (a carried distance is an upper bound on the
//! nearest triangle's, not the distance itself: the tolerances are stated,
//! not derived).

use glam::DVec3;
use rayon::prelude::*;

use super::{Field, Grid, NONE, real};
use crate::mesh::TriMesh;
use crate::technique::exploded::Rng;

/// Where the fast path claims an exact distance: the `f32` rounding of a
/// distance of a few voxels, and the walk's own (voxels).
pub(super) const EXACT: f64 = 2e-6;

/// How far past the nearest triangle's distance one carried through a few
/// layers may be outside a gently concave solid, a bumpy ball or a box
/// (voxels): a voxel's nearest triangle is not always a neighbour's. A
/// stated tolerance, met on these meshes with a little to spare; at a
/// crease (the ball and box's, a model's armpit) it is more.
pub(super) const CARRIED: f64 = 1.0;

/// How far a level set's value (voxels) may be from the reference's
/// signed distance to the (dilated) surface, where that is known: the
/// values past the seeds are carried, as [`CARRIED`], a dilated solid's
/// over its dilation too. A stated tolerance, as [`CARRIED`].
pub(super) const BAND: f64 = 1.5;

/// A number in `0..1` from `rng`.
pub(super) fn unit(rng: &mut Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// A closed ball of `radius` about `centre`, its icosphere vertices pushed
/// in along their rays by seeded amounts: concave in many places, never
/// crossing itself.
pub(super) fn bumpy_ball(rng: &mut Rng, centre: [f32; 3], radius: f32, level: u32) -> TriMesh {
    let ball = crate::synth::Shape::icosphere(radius, level);
    let positions = ball
        .positions
        .iter()
        .map(|p| {
            let k = 0.6 + 0.4 * unit(rng) as f32;
            [0, 1, 2].map(|a| centre[a] + p[a] * k)
        })
        .collect();
    let triangles = ball.indices.chunks(3).map(|t| [t[0], t[1], t[2]]).collect();
    TriMesh {
        positions,
        triangles,
    }
}

/// A box of seeded sides turned about a seeded axis and moved off the
/// lattice by a seeded offset.
pub(super) fn turned_box(rng: &mut Rng, centre: [f32; 3], size: f32) -> TriMesh {
    let half = [0; 3].map(|_| size * (0.25 + 0.25 * unit(rng) as f32));
    let mut m = TriMesh::cuboid(half.map(|h| -h), half);
    let axis = DVec3::new(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5).normalize();
    let turn = glam::DQuat::from_axis_angle(axis, 0.2 + 2.5 * unit(rng));
    for p in &mut m.positions {
        let q = turn * DVec3::from(p.map(f64::from));
        *p = [0, 1, 2].map(|a| centre[a] + q[a] as f32);
    }
    m
}

/// A bumpy ball and a turned box overlapping it: their union is one solid
/// whose winding is 2 where they overlap.
pub(super) fn overlapping(rng: &mut Rng) -> TriMesh {
    let mut m = bumpy_ball(rng, [0.0; 3], 1.0, 2);
    m.append(&turned_box(rng, [0.7, 0.3, -0.2], 1.4));
    m
}

/// The closed solids of a bundled model (tests/data): every mesh's
/// triangles with its holes filled, at rest in its own frame, in one mesh.
pub(super) fn model(rel: &str) -> TriMesh {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel);
    let scene = crate::scene::load_path(&path).unwrap();
    let mut out = TriMesh::default();
    for m in &scene.meshes {
        assert!(m.repair.is_solid(), "{rel}: {} is open", m.name);
        let mut points = m.positions.clone();
        m.repair.append_fill_centres(&mut points);
        out.append(&TriMesh {
            positions: points.iter().map(|p| p.to_array()).collect(),
            triangles: m.solid_triangles().collect(),
        });
    }
    out
}

/// The distance from `q` to segment `a b`.
fn segment_distance(q: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let len = ab.length_squared();
    let s = if len > 0.0 {
        ((q - a).dot(ab) / len).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (q - (a + ab * s)).length()
}

/// The distance from `q` to triangle `t`: to its plane where `q` projects
/// inside it (on the inner side of all three edges), else to its nearest
/// edge.
pub(super) fn triangle_distance(q: DVec3, t: [DVec3; 3]) -> f64 {
    let n = (t[1] - t[0]).cross(t[2] - t[0]);
    if n.length_squared() > 0.0 {
        let inner = (0..3).all(|k| {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            (b - a).cross(q - a).dot(n) >= 0.0
        });
        if inner {
            return (q - t[0]).dot(n).abs() / n.length();
        }
    }
    (0..3)
        .map(|k| segment_distance(q, t[k], t[(k + 1) % 3]))
        .fold(f64::INFINITY, f64::min)
}

/// The ray directions: off every axis, face diagonal and space diagonal,
/// so a ray from a lattice point meets an edge or a vertex of these meshes
/// only by accident, and the majority of three outvotes one accident.
const RAYS: [[f64; 3]; 3] = [
    [0.311_9, 0.580_7, 0.752_2],
    [-0.683_7, 0.305_2, -0.416_1],
    [0.145_3, -0.861_7, 0.269_5],
];

/// The signed crossings of the ray from `q` along `d`: +1 for a face it
/// leaves through (facing along the ray), -1 for one it enters by.
fn ray_winding(q: DVec3, d: DVec3, local: &[DVec3], tris: &[[u32; 3]]) -> i32 {
    let mut w = 0;
    for t in tris {
        let [a, b, c] = t.map(|i| local[i as usize]);
        // Möller and Trumbore.
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det == 0.0 {
            continue;
        }
        let s = q - a;
        let u = s.dot(p) / det;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let r = s.cross(e1);
        let v = d.dot(r) / det;
        if v < 0.0 || u + v > 1.0 || e2.dot(r) / det <= 0.0 {
            continue;
        }
        // det = -(e1 x e2) . d: negative where the face looks along the ray.
        w += if det < 0.0 { 1 } else { -1 };
    }
    w
}

/// The distance from every voxel centre of `grid` to its nearest triangle
/// (voxels), by exhaustive search.
pub(super) fn nearest_distances(grid: &Grid, local: &[DVec3], tris: &[[u32; 3]]) -> Vec<f64> {
    (0..grid.len())
        .into_par_iter()
        .map(|i| {
            let q = DVec3::from(grid.coords(i).map(real));
            tris.iter()
                .map(|t| triangle_distance(q, t.map(|v| local[v as usize])))
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

/// What the reference finds at every voxel of a grid.
pub(super) struct Truth {
    /// The winding number (the majority of the three rays').
    pub winding: Vec<i32>,
    /// The distance to the nearest triangle (voxels).
    pub dist: Vec<f64>,
}

impl Truth {
    /// The reference at every voxel centre of `grid`.
    pub fn of(grid: &Grid, local: &[DVec3], tris: &[[u32; 3]]) -> Self {
        let rays = RAYS.map(|d| DVec3::from(d).normalize());
        let winding = (0..grid.len())
            .into_par_iter()
            .map(|i| {
                let q = DVec3::from(grid.coords(i).map(real));
                let w = rays.map(|d| ray_winding(q, d, local, tris));
                if w[0] == w[1] || w[0] == w[2] {
                    w[0]
                } else {
                    w[1]
                }
            })
            .collect();
        Self {
            winding,
            dist: nearest_distances(grid, local, tris),
        }
    }

    /// Whether voxel `i` is inside the union.
    pub fn inside(&self, i: usize) -> bool {
        self.winding[i] > 0
    }
}

/// A case: a mesh (world units) and its voxel; the grid of voxel centres
/// at the voxel's multiples, `PAD` voxels past the mesh's box; the mesh in
/// grid units; the reference there.
pub(super) struct Case {
    pub name: String,
    pub mesh: TriMesh,
    pub voxel: f64,
    /// The grid's voxel (0, 0, 0) in voxel units.
    pub first: [i64; 3],
    pub grid: Grid,
    pub local: Vec<DVec3>,
    pub truth: Truth,
    /// A bundled model, with features finer than a cell at this resolution.
    pub fine: bool,
}

/// Voxels past a case's box: more than a band's half width and margin.
const PAD: i64 = 6;

impl Case {
    /// `m` at `across` voxels along its longest side, moved off the lattice
    /// by a fraction of a voxel (so that no centre lies on a face of a box
    /// or a bundled model's flat sole).
    fn new(name: String, mut m: TriMesh, across: f64) -> Self {
        let (lo, hi) = m.bounds();
        let longest = (0..3).map(|k| hi[k] - lo[k]).fold(0.0f32, f32::max);
        let voxel = f64::from(longest) / across;
        let shift = [0.313_7, 0.268_3, 0.142_9].map(|s| (s * voxel) as f32);
        for p in &mut m.positions {
            *p = [0, 1, 2].map(|k| p[k] + shift[k]);
        }
        let (lo, hi) = m.bounds();
        let first = lo.map(|c| (f64::from(c) / voxel).floor() as i64 - PAD);
        let last = hi.map(|c| (f64::from(c) / voxel).ceil() as i64 + PAD);
        let grid = Grid {
            origin: DVec3::from(first.map(|c| c as f64)) * voxel,
            h: voxel,
            n: [0, 1, 2].map(|k| (last[k] - first[k] + 1) as usize),
        };
        let local: Vec<DVec3> = m.positions.iter().map(|p| grid.local(*p)).collect();
        let truth = Truth::of(&grid, &local, &m.triangles);
        Self {
            fine: name.contains('/'),
            name,
            mesh: m,
            voxel,
            first,
            grid,
            local,
            truth,
        }
    }

    /// Whether every centre's winding is 0 or 1.
    pub fn simple(&self) -> bool {
        self.truth.winding.iter().all(|w| (0..=1).contains(w))
    }
}

impl Grid {
    /// The same grid.
    pub(super) fn copy(&self) -> Self {
        Self {
            origin: self.origin,
            h: self.h,
            n: self.n,
        }
    }
}

/// A copy of `f`, for a second path to work on.
pub(super) fn copy(f: &Field) -> Field {
    Field {
        grid: f.grid.copy(),
        dist: f.dist.clone(),
        near: f.near.clone(),
        simple: f.simple,
    }
}

/// The test cases, made once for all the twins.
pub(super) fn cases() -> &'static [Case] {
    static CASES: std::sync::OnceLock<Vec<Case>> = std::sync::OnceLock::new();
    CASES.get_or_init(|| {
        let mut rng = Rng::new(37);
        let mut made = Vec::new();
        for (k, (level, across)) in [(2, 24.0), (3, 20.0), (2, 30.0)].into_iter().enumerate() {
            let m = bumpy_ball(&mut rng, [0.1, -0.2, 0.3], 1.0, level);
            made.push((format!("bumpy ball {k}"), m, across));
        }
        for k in 0..3 {
            let m = turned_box(&mut rng, [0.05, 0.1, -0.15], 2.0);
            made.push((format!("turned box {k}"), m, 20.0 + 5.0 * f64::from(k)));
        }
        made.push(("ball and box".into(), overlapping(&mut rng), 30.0));
        for rel in [
            "Fox/Fox.glb",
            "RiggedFigure/RiggedFigure.glb",
            "RiggedSimple/RiggedSimple.glb",
        ] {
            made.push((rel.into(), model(rel), 32.0));
        }
        made.into_par_iter()
            .map(|(name, m, across)| Case::new(name, m, across))
            .collect()
    })
}

/// The reference propagation: [`super::propagate`]'s layers grown over the
/// whole grid, a voxel at a time, each new voxel measuring every distinct
/// nearest triangle of its 26 neighbours (ties to the lower triangle; no
/// cap on the last layer). Returns the voxels of the side(s) with a nearest triangle, in order.
#[allow(clippy::needless_range_loop)] // voxel by voxel, over several arrays
fn propagate_reference(
    f: &mut Field,
    local: &[DVec3],
    tris: &[[u32; 3]],
    (layers, outside): (usize, bool),
) -> Vec<usize> {
    let n = f.grid.n;
    let border = |c: [usize; 3]| (0..3).any(|k| c[k] == 0 || c[k] + 1 == n[k]);
    let around = |c: [usize; 3]| {
        let mut out = Vec::new();
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let q = [c[0] as i64 + dx, c[1] as i64 + dy, c[2] as i64 + dz];
                    if (dx, dy, dz) != (0, 0, 0) && (0..3).all(|k| q[k] >= 0 && q[k] < n[k] as i64)
                    {
                        out.push(f.grid.index(q[0] as usize, q[1] as usize, q[2] as usize));
                    }
                }
            }
        }
        out
    };
    let side: Vec<bool> = f.dist.iter().map(|d| outside || *d < 0.0).collect();
    let mut front: Vec<bool> = (0..f.grid.len())
        .map(|i| f.near[i] != NONE && side[i])
        .collect();
    for _ in 0..layers {
        let mut found = Vec::new();
        for j in 0..f.grid.len() {
            let c = f.grid.coords(j);
            let reached = around(c)
                .into_iter()
                .any(|k| front[k] && !border(f.grid.coords(k)));
            if f.near[j] != NONE || !side[j] || border(c) || !reached {
                continue;
            }
            let q = DVec3::from(c.map(real));
            let (mut d, mut t) = (f32::INFINITY, NONE);
            for k in around(c) {
                let m = f.near[k];
                if m == NONE {
                    continue;
                }
                let e = super::point_triangle_sq(q, tris[m as usize].map(|v| local[v as usize]))
                    .sqrt() as f32;
                if e < d || (e == d && m < t) {
                    (d, t) = (e, m);
                }
            }
            found.push((j, d, t));
        }
        if found.is_empty() {
            break;
        }
        front = vec![false; f.grid.len()];
        for (j, d, t) in found {
            f.dist[j] = if f.dist[j] < 0.0 { -d } else { d };
            f.near[j] = t;
            front[j] = true;
        }
    }
    (0..f.grid.len())
        .filter(|&i| f.near[i] != NONE && side[i])
        .collect()
}

#[allow(clippy::needless_range_loop)] // voxel by voxel, over several arrays
mod tests {
    use super::super::solids::{level_set, level_set_in_tiles};
    use super::super::{Only, band_distances, propagate};
    use super::*;
    use crate::progress::Progress;

    /// The measured voxels of `f` against the exhaustive search over the
    /// triangles `tris`: a voxel asked for within a voxel of one is
    /// measured, to its exact distance; any other measured one holds its
    /// distance to the triangle it names, at least the least; the
    /// unmeasured keep their side at infinity. Returns the voxels measured.
    fn assert_measured(
        what: &str,
        f: &Field,
        local: &[DVec3],
        tris: &[[u32; 3]],
        truth: &[f64],
        asked: impl Fn(usize) -> bool,
    ) -> usize {
        let mut measured = 0;
        for i in 0..f.grid.len() {
            let (d, t) = (f64::from(f.dist[i]).abs(), f.near[i]);
            if !asked(i) {
                assert_eq!(t, NONE, "{what}: voxel {i} not asked for");
            } else if truth[i] <= 1.0 - EXACT {
                assert!(t != NONE, "{what}: voxel {i} at {} unmeasured", truth[i]);
            }
            if t == NONE {
                assert!(
                    d.is_infinite(),
                    "{what}: voxel {i} at {d} names no triangle"
                );
                continue;
            }
            measured += 1;
            let own = triangle_distance(
                DVec3::from(f.grid.coords(i).map(real)),
                tris[t as usize].map(|v| local[v as usize]),
            );
            assert!(
                (d - own).abs() <= EXACT,
                "{what}: voxel {i}: {d} to {t}, {own}"
            );
            assert!(
                d >= truth[i] - EXACT,
                "{what}: voxel {i}: {d} < {}",
                truth[i]
            );
            if truth[i] <= 1.0 {
                assert!(
                    d <= truth[i] + EXACT,
                    "{what}: voxel {i}: {d} > {}",
                    truth[i]
                );
            }
        }
        measured
    }

    /// The field's sides against the rays' everywhere.
    fn assert_sides(c: &Case, f: &Field) {
        for i in 0..c.grid.len() {
            let inside = c.truth.inside(i);
            assert_eq!(f.dist[i] < 0.0, inside, "{}: side of {i}", c.name);
        }
    }

    #[test]
    fn inside_and_band_distances_match_ray_crossings_and_the_nearest_triangle() {
        for c in cases() {
            let (name, tris, local) = (&c.name, &c.mesh.triangles, &c.local[..]);
            let signs = Field::inside(c.grid.copy(), local, tris);
            assert_eq!(signs.simple, c.simple(), "{name}: simple");
            assert_sides(c, &signs);
            // The whole walk.
            let mut f = copy(&signs);
            band_distances(&mut f, local, tris, Only::default());
            let n = assert_measured(name, &f, local, tris, &c.truth.dist, |_| true);
            assert!(n > 500, "{name}: {n} measured");
            assert_sides(c, &f);
            // The inside only, behind each triangle where the field is
            // simple.
            let mut f = copy(&signs);
            let inside = Only {
                inside: true,
                ..Only::default()
            };
            band_distances(&mut f, local, tris, inside);
            let n = assert_measured(name, &f, local, tris, &c.truth.dist, |i| c.truth.inside(i));
            assert!(n > 100, "{name}: {n} inside measured");
            // Two voxels in three, to every other triangle.
            let voxels: Vec<bool> = (0..c.grid.len()).map(|i| i % 3 != 1).collect();
            let triangles: Vec<bool> = (0..tris.len()).map(|t| t % 2 == 0).collect();
            let marked: Vec<[u32; 3]> = tris.iter().step_by(2).copied().collect();
            let mut f = copy(&signs);
            let only = Only {
                voxels: Some(&voxels),
                triangles: Some(&triangles),
                inside: false,
            };
            band_distances(&mut f, local, tris, only);
            for t in &mut f.near {
                if *t != NONE {
                    assert_eq!(*t % 2, 0, "{name}: an unmarked triangle");
                    *t /= 2; // its number among the marked
                }
            }
            let truth = nearest_distances(&c.grid, local, &marked);
            assert_measured(name, &f, local, &marked, &truth, |i| voxels[i]);
        }
    }

    /// Seeds as the rasteriser's tiles have them: the voxels next to a
    /// change of sign, measured.
    fn seeded(c: &Case) -> Field {
        let mut f = Field::inside(c.grid.copy(), &c.local, &c.mesh.triangles);
        let (mut outer, mut inner) = (Vec::new(), Vec::new());
        f.surface_voxels(&mut outer, &mut inner);
        let surface: Vec<bool> = outer.iter().zip(&inner).map(|(a, b)| *a || *b).collect();
        let only = Only {
            voxels: Some(&surface),
            ..Only::default()
        };
        band_distances(&mut f, &c.local, &c.mesh.triangles, only);
        f
    }

    /// The fast propagation gives what the reference's layers give, voxel
    /// for voxel and bit for bit (past the last layer's cap: a distance
    /// past it too); every carried distance is one to a real triangle, so
    /// at least the nearest's, and at most a seed's (within a voxel) plus
    /// a diagonal step a layer; on the gently concave balls and the boxes,
    /// outside, within [`CARRIED`] of the nearest.
    #[test]
    fn propagation_matches_layers_grown_voxel_by_voxel() {
        // (layers, both sides, the last layer's cap).
        let runs = [(4, true, 3.0), (3, false, f32::INFINITY), (2, true, 0.8)];
        for c in cases() {
            let (tris, local) = (&c.mesh.triangles, &c.local[..]);
            let seeds = seeded(c);
            for (layers, outside, cap) in runs {
                let what = format!("{}, {layers} layers, outside {outside}, cap {cap}", c.name);
                let mut fast = copy(&seeds);
                let listed = propagate(&mut fast, local, tris, (layers, outside, cap), None);
                let mut slow = copy(&seeds);
                let expected = propagate_reference(&mut slow, local, tris, (layers, outside));
                assert_eq!(listed, expected, "{what}: the voxels with a triangle");
                let reach = 1.0 + layers as f64 * 3f64.sqrt() + EXACT;
                let gentle =
                    outside && (c.name.starts_with("bumpy") || c.name.starts_with("turned"));
                for i in 0..c.grid.len() {
                    let (a, b) = ((fast.dist[i], fast.near[i]), (slow.dist[i], slow.near[i]));
                    if b.0.abs() >= cap {
                        let past = a.0.abs() >= cap && (a.1 == NONE) == (b.1 == NONE);
                        assert!(past, "{what}: {a:?} for {b:?} at {i}");
                        assert_eq!(a.0 < 0.0, b.0 < 0.0, "{what}: side of {i}");
                        continue;
                    }
                    assert_eq!(a.0.to_bits(), b.0.to_bits(), "{what}: distance at {i}");
                    assert_eq!(a.1, b.1, "{what}: triangle at {i}");
                    if a.1 == NONE || seeds.near[i] != NONE {
                        continue;
                    }
                    let (d, truth) = (f64::from(a.0.abs()), c.truth.dist[i]);
                    assert!(d >= truth - EXACT && d <= reach, "{what}: {d} at {i}");
                    if gentle {
                        assert!(d - truth < CARRIED, "{what}: {d} for {truth} at {i}");
                    }
                }
            }
        }
    }

    /// Every active voxel of a level set: (voxel, value).
    fn band(ls: &crate::vdb::LevelSet) -> std::collections::BTreeMap<[i32; 3], u32> {
        let leaves = ls.leaves().unwrap();
        let mut out = std::collections::BTreeMap::new();
        for (k, o) in leaves.origins.iter().enumerate() {
            for n in 0..crate::vdb::Leaves::SIZE {
                if leaves.active[k * 8 + n / 64] & (1 << (n % 64)) != 0 {
                    let at = [
                        o[0] + (n >> 6) as i32,
                        o[1] + ((n >> 3) & 7) as i32,
                        o[2] + (n & 7) as i32,
                    ];
                    out.insert(at, leaves.values_of(k)[n].to_bits());
                }
            }
        }
        out
    }

    /// The tiled rasteriser's level set, in small tiles and in one: the
    /// same voxels and values; its sides everywhere those of the rays (for
    /// a dilated one: the rays' or within the dilation, off its surface by
    /// [`BAND`]); its band within the half width of the surface, each value
    /// at least the nearest triangle's distance; and where the nearest
    /// triangle is on the surface (outside, or inside a simple solid) and
    /// the solid has no feature finer than a cell (not the models), every
    /// voxel the reference puts within the half width less [`BAND`] in the
    /// band and every value within [`BAND`] of the reference.
    #[test]
    fn tiled_level_sets_match_the_rays_and_the_nearest_triangle() {
        let half = 3.0f32;
        for c in cases() {
            let points: Vec<f32> = c.mesh.positions.iter().flatten().copied().collect();
            let tris: Vec<u32> = c.mesh.triangles.iter().flatten().copied().collect();
            for dilation in [0.0, 1.5] {
                let what = format!("{}, dilated {dilation}", c.name);
                let p = Progress::new();
                let size = (c.voxel, half, dilation * c.voxel);
                // Two leaves wide, and as the grid is (one tile here).
                let small = level_set_in_tiles(&points, &tris, size, &p, 1).unwrap();
                let one = level_set(&points, &tris, c.voxel, half, size.2, &p).unwrap();
                let active = band(&small);
                assert!(active == band(&one), "{what}: tiles change the band");
                assert_level_set(c, &what, &small, &active, (half, dilation));
            }
        }
    }

    /// The level set `ls` of case `c`, its band `active`, against the
    /// reference at every voxel of the case's grid.
    fn assert_level_set(
        c: &Case,
        what: &str,
        ls: &crate::vdb::LevelSet,
        active: &std::collections::BTreeMap<[i32; 3], u32>,
        (half, r): (f32, f64),
    ) {
        let g = &c.grid;
        let at = |i: usize| {
            let v = g.coords(i);
            [0, 1, 2].map(|k| (c.first[k] + v[k] as i64) as i32)
        };
        let all: Vec<[i32; 3]> = (0..g.len()).map(at).collect();
        let inside = ls.inside_at(&all).unwrap();
        let simple = c.simple();
        let mut seen = 0;
        for i in 0..g.len() {
            let (d, solid) = (c.truth.dist[i], c.truth.inside(i));
            // The dilated solid: the solid and all within `r` of it (the
            // solid's own sides exact, the dilation's as carried).
            if r == 0.0 || (d - r).abs() > BAND {
                assert_eq!(inside[i], solid || d < r, "{what}: side of {:?}", at(i));
            }
            let value = active
                .get(&at(i))
                .map(|v| f64::from(f32::from_bits(*v)) / c.voxel);
            // Outside, or inside a simple solid, the nearest triangle is on
            // the surface; on a model at this resolution it may be a
            // feature finer than a cell, which the level set does not show.
            let known = (!solid || simple) && !c.fine;
            // The signed distance to the dilated surface, where known.
            let sdf = if solid { -d - r } else { d - r };
            match value {
                None => assert!(
                    !known || sdf.abs() >= f64::from(half) - BAND,
                    "{what}: {:?} at {sdf} not in the band",
                    at(i)
                ),
                Some(v) => {
                    seen += 1;
                    assert!(v.abs() < f64::from(half), "{what}: {v} in the band");
                    assert_eq!(v < 0.0, inside[i], "{what}: side of {v}");
                    if solid || d >= r {
                        // Past the dilation outside, at least the nearest
                        // triangle's distance from it.
                        assert!(
                            v.abs() >= sdf.abs() - EXACT.max(1e-4),
                            "{what}: {v} < {sdf}"
                        );
                    }
                    if known {
                        assert!(
                            (v - sdf).abs() < BAND,
                            "{what}: {v} for {sdf} at {:?}",
                            at(i)
                        );
                    }
                }
            }
        }
        assert_eq!(seen, active.len(), "{what}: band voxels off the grid");
    }
}
