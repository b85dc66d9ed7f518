//! Self-intersection: pairs of triangles that cross each other (two
//! overlapping shells, a surface folded through itself). Triangles that share
//! an edge are neighbours; triangles that share one vertex cross when the
//! edge of one opposite that vertex passes through the other (a fold, as an
//! edge collapse can make); coplanar contact is not counted.
//!
//! Triangles are binned ([`Bins`]) in a grid of about one triangle per cell;
//! pairs in a cell with overlapping boxes get Möller's interval test in f64.

use glam::DVec3;
use rayon::prelude::*;

use super::TriMesh;
use super::bins::Bins;

fn plane_side(n: DVec3, d: f64, p: [DVec3; 3]) -> [f64; 3] {
    p.map(|q| n.dot(q) + d)
}

/// True when triangles `a` and `b` cross (not merely touch in a plane).
pub fn triangles_intersect(a: [DVec3; 3], b: [DVec3; 3]) -> bool {
    let eps = 1e-12;
    let nb = (b[1] - b[0]).cross(b[2] - b[0]);
    let db = -nb.dot(b[0]);
    let sa = plane_side(nb, db, a);
    let scale_b = nb.length() * (a[0] - b[0]).length().max(1e-30);
    if sa.iter().all(|&s| s > eps * scale_b) || sa.iter().all(|&s| s < -eps * scale_b) {
        return false;
    }
    let na = (a[1] - a[0]).cross(a[2] - a[0]);
    let da = -na.dot(a[0]);
    let sb = plane_side(na, da, b);
    let scale_a = na.length() * (b[0] - a[0]).length().max(1e-30);
    if sb.iter().all(|&s| s > eps * scale_a) || sb.iter().all(|&s| s < -eps * scale_a) {
        return false;
    }
    let dir = na.cross(nb);
    if dir.length_squared() < 1e-24 * na.length_squared() * nb.length_squared() {
        return false; // coplanar: contact, not crossing
    }
    // Interval of each triangle on the line of intersection.
    let interval = |t: [DVec3; 3], s: [f64; 3]| -> Option<(f64, f64)> {
        let proj = t.map(|p| dir.dot(p));
        let mut pts = Vec::with_capacity(2);
        for i in 0..3 {
            let j = (i + 1) % 3;
            if s[i] == 0.0 {
                pts.push(proj[i]);
            }
            if (s[i] > 0.0 && s[j] < 0.0) || (s[i] < 0.0 && s[j] > 0.0) {
                pts.push(proj[i] + (proj[j] - proj[i]) * s[i] / (s[i] - s[j]));
            }
        }
        let lo = pts.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = pts.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo <= hi).then_some((lo, hi))
    };
    match (interval(a, sa), interval(b, sb)) {
        (Some((a0, a1)), Some((b0, b1))) => {
            let overlap = a1.min(b1) - a0.max(b0);
            overlap > 1e-9 * (a1 - a0).abs().max((b1 - b0).abs()).max(1e-30)
        }
        _ => false,
    }
}

/// True when triangles `a` and `b`, which share the vertex at `a[i]` and
/// `b[j]` and no other, cross beyond it (a fold through the surface). Their
/// planes meet in a line through the shared vertex; the triangles' common
/// part is more than the vertex exactly when one direction of that line
/// points into both triangles' corners there. Strictly into both, by more
/// than rounding, counts; along an edge is contact, and coplanar triangles
/// are contact, as [`triangles_intersect`] has them.
pub fn fold_at_vertex(a: [DVec3; 3], i: usize, b: [DVec3; 3], j: usize) -> bool {
    let corner = |t: [DVec3; 3], k: usize| {
        let v = t[k];
        (t[(k + 1) % 3] - v, t[(k + 2) % 3] - v)
    };
    let ((a1, a2), (b1, b2)) = (corner(a, i), corner(b, j));
    let (na, nb) = (a1.cross(a2), b1.cross(b2));
    let d = na.cross(nb);
    if d.length_squared() <= 1e-24 * na.length_squared() * nb.length_squared() {
        return false;
    }
    // Whether `d` (+1) or `-d` (-1) points strictly into the corner between
    // `e1` and `e2` of normal `n`, or neither (0).
    let into = |e1: DVec3, e2: DVec3, n: DVec3| {
        let scale = 1e-12 * e1.length().max(e2.length()) * d.length() * n.length();
        let (s1, s2) = (e1.cross(d).dot(n), d.cross(e2).dot(n));
        if s1 > scale && s2 > scale {
            1
        } else if s1 < -scale && s2 < -scale {
            -1
        } else {
            0
        }
    };
    let side = into(a1, a2, na);
    side != 0 && side == into(b1, b2, nb)
}

/// What two triangles (vertex indices) share.
enum Shared {
    Nothing,
    /// One vertex: corner `.0` of the first, `.1` of the second.
    Vertex(usize, usize),
    /// An edge or more.
    Edge,
}

/// What triangles `x` and `y` share.
fn shared(x: &[u32; 3], y: &[u32; 3]) -> Shared {
    let mut found = Shared::Nothing;
    for (i, v) in x.iter().enumerate() {
        if let Some(j) = y.iter().position(|w| w == v) {
            found = match found {
                Shared::Nothing => Shared::Vertex(i, j),
                _ => return Shared::Edge,
            };
        }
    }
    found
}

/// Number of intersecting triangle pairs, counting at most `limit`. Time
/// is not bounded on a hostile mesh (many distinct triangles in one cell):
/// [`self_intersections_within`] is.
pub fn self_intersections(mesh: &TriMesh, limit: usize) -> usize {
    self_intersections_within(mesh, limit, u64::MAX).unwrap_or(limit)
}

/// The candidate pairs [`self_intersections_within`] tests at most for a
/// mesh of `triangles`: 64 a triangle and 10^8 more (about a second), far
/// above what a mesh of about one triangle per cell needs.
pub fn pair_budget(triangles: usize) -> u64 {
    64 * triangles as u64 + 100_000_000
}

/// Triangles that repeat an earlier one's three vertices: a copy crosses
/// what its original crosses, so only the first is tested.
fn repeats(mesh: &TriMesh) -> Vec<bool> {
    let key = |t: [u32; 3]| {
        let mut k = t;
        k.sort_unstable();
        k
    };
    // By the two lower vertices (a linear sort), then each run of equal
    // pairs by the third vertex: the order of (sorted vertices, index).
    let keys: Vec<[u32; 3]> = mesh.triangles.par_iter().map(|t| key(*t)).collect();
    let top = keys.iter().map(|k| k[2]).max().unwrap_or(0);
    let mut order: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
    let k = |i: &u32| keys[*i as usize];
    super::radix::sort_by_pair(&mut order, top, |i| (k(i)[0], k(i)[1]));
    let mut repeat = vec![false; mesh.triangles.len()];
    for run in order.chunk_by_mut(|x, y| k(x)[..2] == k(y)[..2]) {
        if run.len() < 2 {
            continue;
        }
        run.sort_unstable_by_key(|i| (k(i)[2], *i));
        for w in run.windows(2) {
            if k(&w[0]) == k(&w[1]) {
                repeat[w[1] as usize] = true;
            }
        }
    }
    repeat
}

/// The runs of `entries` that share a cell and hold two or more triangles.
fn cell_groups(entries: &[(u32, u32)]) -> Vec<(usize, usize)> {
    let mut groups = Vec::new();
    let mut i = 0;
    while i < entries.len() {
        let mut j = i + 1;
        while j < entries.len() && entries[j].0 == entries[i].0 {
            j += 1;
        }
        if j - i > 1 {
            groups.push((i, j));
        }
        i = j;
    }
    groups
}

/// As [`self_intersections`], or `None` when the grid holds more than
/// `budget` candidate pairs (triangles crowded into few cells), before any
/// is tested. Repeated triangles (the same three vertices) count once.
pub fn self_intersections_within(mesh: &TriMesh, limit: usize, budget: u64) -> Option<usize> {
    crossing_pairs_within(mesh, limit, budget).map(|pairs| pairs.len())
}

/// The pairs of triangles that cross (indices into `mesh.triangles`, the
/// lower first), at most `limit` of them, in the grid's cell order; `None`
/// as [`self_intersections_within`].
pub fn crossing_pairs_within(mesh: &TriMesh, limit: usize, budget: u64) -> Option<Vec<[u32; 2]>> {
    pairs_within(mesh, limit, budget, None)
}

/// As [`crossing_pairs_within`], and the pairs that touch: a corner of
/// one within `contact` of the other, which shares no vertex with it or
/// shares one other than that corner ([`touching`]). A reduction can
/// leave a corner on another triangle's edge that no crossing test
/// counts, and a slicer or MeshLab's self-intersection filter takes for
/// one.
pub fn crossing_or_touching_pairs_within(
    mesh: &TriMesh,
    limit: usize,
    budget: u64,
    contact: f64,
) -> Option<Vec<[u32; 2]>> {
    pairs_within(mesh, limit, budget, Some(contact))
}

/// As [`crossing_or_touching_pairs_within`], testing only the pairs with a
/// triangle `changed` says changed (one flag a triangle): after a change
/// to some triangles, a pair of unchanged ones is as it was. The budget is
/// the whole grid's, as there.
pub fn changed_crossing_or_touching_pairs_within(
    mesh: &TriMesh,
    changed: &[bool],
    (limit, budget): (usize, u64),
    contact: f64,
) -> Option<Vec<[u32; 2]>> {
    pairs_among(mesh, limit, budget, (Some(contact), Some(changed)))
}

/// Whether the triangles `pair` of `mesh` cross: a crossing when they
/// share no vertex, a fold when they share one.
pub fn crosses(mesh: &TriMesh, pair: [u32; 2]) -> bool {
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    let [x, y] = pair.map(|t| mesh.triangles[t as usize]);
    match shared(&x, &y) {
        Shared::Nothing => triangles_intersect(x.map(p), y.map(p)),
        Shared::Vertex(i, j) => fold_at_vertex(x.map(p), i, y.map(p), j),
        Shared::Edge => false,
    }
}

/// Whether a corner of `a` other than its corner `skip.0`, or one of `b`
/// other than `skip.1`, lies within `contact` of the other triangle.
pub fn touching(a: [DVec3; 3], b: [DVec3; 3], skip: (usize, usize), contact: f64) -> bool {
    let near =
        |p: DVec3, t: [DVec3; 3]| super::simplify::point_triangle(p, t[0], t[1], t[2]) <= contact;
    (0..3).any(|k| k != skip.0 && near(a[k], b)) || (0..3).any(|k| k != skip.1 && near(b[k], a))
}

/// The crossing pairs, and with `contact` the touching ones too.
fn pairs_within(
    mesh: &TriMesh,
    limit: usize,
    budget: u64,
    contact: Option<f64>,
) -> Option<Vec<[u32; 2]>> {
    pairs_among(mesh, limit, budget, (contact, None))
}

/// As [`pairs_within`], among the pairs with a triangle `changed` says
/// changed when it is given.
fn pairs_among(
    mesh: &TriMesh,
    limit: usize,
    budget: u64,
    (contact, changed): (Option<f64>, Option<&[bool]>),
) -> Option<Vec<[u32; 2]>> {
    let tested = |a: usize, b: usize| changed.is_none_or(|c| c[a] || c[b]);
    let n = mesh.triangles.len();
    if n < 2 {
        return Some(Vec::new());
    }
    let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
    // About one triangle per cell; the repeats found beside the binning
    // (each is sequential in parts).
    let (mut bins, repeat) = rayon::join(|| Bins::new(mesh, 0.0, 1.5), || repeats(mesh));
    let mut entries = std::mem::take(&mut bins.entries);
    entries.retain(|e| !repeat[e.1 as usize]);
    let boxes = &bins.boxes;
    let groups = cell_groups(&entries);
    let pairs: u64 = groups
        .iter()
        .map(|&(s, e)| ((e - s) as u64).saturating_mul((e - s - 1) as u64) / 2)
        .fold(0, u64::saturating_add);
    let fans = Fans::of(mesh, &repeat);
    if pairs.saturating_add(fans.pairs()) > budget {
        return None;
    }
    let found = std::sync::atomic::AtomicUsize::new(0);
    let crossing: Vec<[u32; 2]> = groups
        .par_iter()
        .flat_map_iter(|&(s, e)| {
            let mut here = Vec::new();
            if found.load(std::sync::atomic::Ordering::Relaxed) >= limit {
                return here;
            }
            let cell_key = entries[s].0;
            for a in s..e {
                for b in a + 1..e {
                    let (ta, tb) = (entries[a].1 as usize, entries[b].1 as usize);
                    if !tested(ta, tb) {
                        continue;
                    }
                    let (x, y) = (&mesh.triangles[ta], &mesh.triangles[tb]);
                    // Neighbours are the fans' (`folds`).
                    if x.iter().any(|v| y.contains(v)) {
                        continue;
                    }
                    let (ba, bb) = (boxes[ta], boxes[tb]);
                    if (ba.0.cmpgt(bb.1)).any() || (bb.0.cmpgt(ba.1)).any() {
                        continue;
                    }
                    // Count a pair only in the first cell both boxes share.
                    if bins.key(bins.cell_of(ba.0.max(bb.0).as_dvec3())) != cell_key {
                        continue;
                    }
                    let (a, b) = (x.map(p), y.map(p));
                    let touch = |c| touching(a, b, (3, 3), c);
                    if triangles_intersect(a, b) || contact.is_some_and(touch) {
                        found.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        here.push([ta.min(tb) as u32, ta.max(tb) as u32]);
                    }
                }
            }
            here
        })
        .collect();
    let mut crossing = crossing;
    if crossing.len() < limit {
        crossing.extend(fans.folds(mesh, limit - crossing.len(), (contact, &tested)));
    }
    Some(crossing.into_iter().take(limit).collect())
}

/// Each vertex's triangles (repeats left out): every pair of triangles that
/// share exactly one vertex is in that vertex's fan, and only there.
struct Fans {
    starts: Vec<u32>,
    triangles: Vec<u32>,
}

impl Fans {
    fn of(mesh: &TriMesh, repeat: &[bool]) -> Self {
        let mut starts = vec![0u32; mesh.positions.len() + 1];
        let kept = || {
            mesh.triangles
                .iter()
                .enumerate()
                .filter(|(t, _)| !repeat[*t])
        };
        for (_, tri) in kept() {
            for &v in tri {
                starts[v as usize + 1] += 1;
            }
        }
        for v in 1..starts.len() {
            starts[v] += starts[v - 1];
        }
        let mut fill = starts.clone();
        let mut triangles = vec![0u32; starts[starts.len() - 1] as usize];
        for (t, tri) in kept() {
            for &v in tri {
                triangles[fill[v as usize] as usize] = t as u32;
                fill[v as usize] += 1;
            }
        }
        Self { starts, triangles }
    }

    fn fan(&self, v: usize) -> &[u32] {
        &self.triangles[self.starts[v] as usize..self.starts[v + 1] as usize]
    }

    /// The pairs the fans hold (a fold test each at most).
    fn pairs(&self) -> u64 {
        self.starts
            .windows(2)
            .map(|w| {
                let n = u64::from(w[1] - w[0]);
                n * n.saturating_sub(1) / 2
            })
            .fold(0, u64::saturating_add)
    }

    /// The pairs that share one vertex and fold ([`fold_at_vertex`]), or
    /// with `contact` touch beside it ([`touching`]), the lower first, in
    /// vertex order, at most `limit`.
    fn folds(
        &self,
        mesh: &TriMesh,
        limit: usize,
        (contact, tested): (Option<f64>, &(dyn Fn(usize, usize) -> bool + Sync)),
    ) -> Vec<[u32; 2]> {
        let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
        let corners = |t: u32| mesh.triangles[t as usize].map(p);
        let found: Vec<[u32; 2]> = (0..mesh.positions.len())
            .into_par_iter()
            .flat_map_iter(|v| {
                let fan = self.fan(v);
                let mut here = Vec::new();
                for (k, &a) in fan.iter().enumerate() {
                    for &b in &fan[k + 1..] {
                        if !tested(a as usize, b as usize) {
                            continue;
                        }
                        let (x, y) = (&mesh.triangles[a as usize], &mesh.triangles[b as usize]);
                        let Shared::Vertex(i, j) = shared(x, y) else {
                            continue;
                        };
                        let (ta, tb) = (corners(a), corners(b));
                        let touch = |c| touching(ta, tb, (i, j), c);
                        if fold_at_vertex(ta, i, tb, j) || contact.is_some_and(touch) {
                            here.push([a.min(b), a.max(b)]);
                        }
                    }
                }
                here
            })
            .collect();
        found.into_iter().take(limit).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_and_touching_triangles() {
        let t = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
            [DVec3::from(a), DVec3::from(b), DVec3::from(c)]
        };
        let flat = t([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]);
        let through = t([0.5, 0.5, -1.0], [0.5, 0.5, 1.0], [0.6, 0.4, 1.0]);
        assert!(triangles_intersect(flat, through));
        let above = t([0.5, 0.5, 0.5], [0.5, 0.5, 1.0], [0.6, 0.4, 1.0]);
        assert!(!triangles_intersect(flat, above));
        let beside = t([3.0, 0.0, -1.0], [3.0, 0.0, 1.0], [3.1, 0.1, 1.0]);
        assert!(!triangles_intersect(flat, beside));
    }

    /// Two triangles on the shared vertex at the origin: a fan neighbour
    /// meets it there only; one folded back through it crosses; one whose
    /// far corner only touches its plane does not.
    #[test]
    fn a_fold_at_a_shared_vertex() {
        let v = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
        let base = [v(0.0, 0.0, 0.0), v(2.0, 0.0, 0.0), v(0.0, 2.0, 0.0)];
        let neighbour = [v(0.0, 0.0, 0.0), v(0.0, 2.0, 0.0), v(-2.0, 0.0, 0.5)];
        assert!(!fold_at_vertex(base, 0, neighbour, 0));
        // Its far edge runs through the base's inside, below and above it.
        let folded = [v(0.0, 0.0, 0.0), v(1.0, 0.5, -1.0), v(0.5, 1.0, 1.0)];
        assert!(fold_at_vertex(base, 0, folded, 0));
        assert!(fold_at_vertex(folded, 0, base, 0), "either way round");
        // A corner on the base's plane, inside it, the other above: contact.
        let touching = [v(0.0, 0.0, 0.0), v(0.5, 0.5, 0.0), v(0.5, 1.0, 1.0)];
        assert!(!fold_at_vertex(base, 0, touching, 0));
        // The mesh-level count sees the fold: the two triangles, sharing
        // vertex 0, and nothing in a plain fan.
        let positions: Vec<[f32; 3]> = base
            .iter()
            .chain(&folded[1..])
            .map(|p| p.to_array().map(|c| c as f32))
            .collect();
        let mesh = TriMesh {
            positions,
            triangles: vec![[0, 1, 2], [0, 3, 4]],
        };
        assert_eq!(self_intersections(&mesh, 10), 1);
    }

    /// The grid and the fans against every pair: a ball's mesh with its
    /// vertices shaken by up to 0.6 voxel (so it crosses and folds) gives
    /// the same crossing pairs both ways.
    #[test]
    fn the_grid_and_the_fans_find_what_every_pair_finds() {
        let ball = crate::vdb::LevelSet::from_spheres(&[[0.0; 3]], &[5.0], 1.0, 3.0).expect("ball");
        let raw = ball.to_raw_mesh().expect("mesh");
        let mut rng = crate::technique::exploded::Rng::new(12345);
        let mut shake = || (rng.unit() - 0.5) * 1.2;
        let mesh = TriMesh {
            positions: raw
                .points
                .chunks(3)
                .map(|p| [p[0] + shake(), p[1] + shake(), p[2] + shake()])
                .collect(),
            triangles: raw
                .triangles
                .chunks(3)
                .map(|t| [t[0], t[1], t[2]])
                .chain(
                    raw.quads
                        .chunks(4)
                        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]),
                )
                .collect(),
        };
        let every = every_pair(&mesh, None);
        let mut found = crossing_pairs_within(&mesh, usize::MAX, u64::MAX).expect("tested");
        found.sort_unstable();
        assert!(every.len() > 10, "the shaken ball crosses: {}", every.len());
        assert!(
            every.iter().any(|&[a, b]| matches!(
                shared(&mesh.triangles[a as usize], &mesh.triangles[b as usize]),
                Shared::Vertex(..)
            )),
            "and folds"
        );
        assert_eq!(found, every);
        let crossings = every.len();
        let contact = 0.05;
        let every = every_pair(&mesh, Some(contact));
        let mut found = crossing_or_touching_pairs_within(&mesh, usize::MAX, u64::MAX, contact)
            .expect("tested");
        found.sort_unstable();
        assert!(
            every.len() > crossings + 10,
            "and touches: {} against {crossings} crossing",
            every.len()
        );
        assert_eq!(found, every);
    }

    /// Every pair of `mesh` that crosses, folds, or with `contact` touches
    /// (a corner within it of the other, boxes overlapping when they share
    /// no vertex), by brute force.
    fn every_pair(mesh: &TriMesh, contact: Option<f64>) -> Vec<[u32; 2]> {
        let p = |i: u32| DVec3::from(mesh.positions[i as usize].map(f64::from));
        let boxes = |t: [DVec3; 3]| (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
        let mut every = Vec::new();
        for a in 0..mesh.triangles.len() {
            for b in a + 1..mesh.triangles.len() {
                let (x, y) = (mesh.triangles[a].map(p), mesh.triangles[b].map(p));
                let ((xl, xh), (yl, yh)) = (boxes(x), boxes(y));
                let apart = xl.cmpgt(yh).any() || yl.cmpgt(xh).any();
                let touch = |skip| contact.is_some_and(|c| touching(x, y, skip, c));
                let pair = [a as u32, b as u32];
                let hit = match shared(&mesh.triangles[a], &mesh.triangles[b]) {
                    Shared::Nothing => !apart && (crosses(mesh, pair) || touch((3, 3))),
                    Shared::Vertex(i, j) => crosses(mesh, pair) || touch((i, j)),
                    Shared::Edge => false,
                };
                if hit {
                    every.push([a as u32, b as u32]);
                }
            }
        }
        every
    }
}
