//! Spacing by the fastest point: the next copy of a part is placed at the
//! earliest time at which any of its surface points has travelled the
//! spacing, measured as the straight distance from where that point was at
//! the part's last copy.
//!
//! The displacement `D(t)` is the largest distance between a vertex at `t`
//! and the same vertex at the last copy. The search steps a fixed grid of
//! times over the range (`samples_per_second`, at least [`MIN_STEPS`] steps
//! in all and at most [`MAX_STEPS`], shared by every part and posed once per
//! time); the bracket is the first grid step after the last copy whose end
//! has `D >= spacing`, and bisection on the exact pose within that step
//! ([`MAX_BISECTIONS`] halvings at most, or until the times meet in `f32`)
//! gives the copy's time, the end of the last halved interval, so that `D`
//! there is at least the spacing. After a copy the search goes on from the
//! copy's time, within the same step when the motion is fast.
//!
//! Guarantees: `D < spacing` at every grid time between two copies, so the
//! copy is the first crossing the grid can see; within the bracketing step
//! it is the first crossing when `D` rises through the spacing once there.
//! Limits: a point that travels the spacing and comes back within one grid
//! step (1/`samples_per_second` s) is missed, and within a step where `D`
//! crosses the spacing more than once bisection may find a later crossing
//! of that step. A mesh sequence's runs whose frames do not correspond
//! (other vertices) have no common points: across such a change the
//! distance is that of the frames' centres, as the centre rule's.
//!
//! Work is bounded: poses are at most the grid's steps (and a quarter of
//! them again for [`fewest_copies`], which refuses a job over `max_copies`
//! before the search) plus [`MAX_BISECTIONS`] per copy; copies are counted
//! after every chunk of steps and refused once all parts together pass
//! `max_copies`.

use glam::Vec3;
use rayon::prelude::*;

use super::super::TimeRange;
use crate::error::{Error, Result};

/// Fewest grid steps over the range.
pub const MIN_STEPS: usize = 64;
/// Most grid steps over the range (a longer clip is stepped more coarsely).
pub const MAX_STEPS: usize = 1 << 17;
/// Most halvings of one bracket.
pub const MAX_BISECTIONS: usize = 40;
/// Grid steps posed together (the poses of one chunk are held at once).
const CHUNK: usize = 32;

/// A track's surface at one time: which part carries it and its surface
/// vertices (print millimetres).
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    /// The part (a mesh sequence's run) whose vertices these are.
    pub part: usize,
    /// Surface vertices.
    pub points: Vec<Vec3>,
}

impl Shape {
    fn centre(&self) -> Vec3 {
        self.points.iter().copied().sum::<Vec3>() / self.points.len().max(1) as f32
    }
}

/// The motion of the parts, as the fastest-point rule reads it.
pub trait Motion: Sync {
    /// Whatever one time's posing shares between parts.
    type Pose: Send + Sync;
    /// The scene posed at time `t`.
    fn pose(&self, t: f32) -> Self::Pose;
    /// Track `track`'s surface in `pose` (taken at time `t`).
    fn shape(&self, track: usize, pose: &Self::Pose, t: f32) -> Shape;
    /// Whether the vertices of parts `a` and `b` are the same points.
    fn corresponds(&self, a: usize, b: usize) -> bool;
    /// Whether track `track` is one part at every time (not a mesh
    /// sequence's runs).
    fn one_part(&self, track: usize) -> bool;
}

/// How far `b` is from `a`: the largest vertex displacement and its vertex
/// when their points correspond, else the distance of their centres.
pub fn displacement(m: &impl Motion, a: &Shape, b: &Shape) -> (f32, Option<usize>) {
    let same = a.part == b.part || m.corresponds(a.part, b.part);
    if !same || a.points.len() != b.points.len() {
        return (a.centre().distance(b.centre()), None);
    }
    let mut best = (0.0f32, None);
    for (i, (p, q)) in a.points.iter().zip(&b.points).enumerate() {
        let d = p.distance(*q);
        if d > best.0 {
            best = (d, Some(i));
        }
    }
    best
}

/// One part's copies by the fastest point.
#[derive(Debug, Clone, PartialEq)]
pub struct Walked {
    /// The spacing (mm).
    pub spacing: f32,
    /// Copy times, the start first.
    pub times: Vec<f32>,
    /// For every copy after the first, the vertex whose displacement set it
    /// (at the end of the range: the vertex that had moved furthest; `None`:
    /// the centre, across frames that do not correspond).
    pub pacers: Vec<Option<usize>>,
    /// The displacements the rule measured between successive copies, summed (mm).
    pub measured: f64,
    /// The surface at the first copy.
    pub first: Shape,
}

/// One track's search state.
struct Walk {
    track: usize,
    out: Walked,
    reference: Shape,
    /// The latest time known to have `D < spacing` (or the last copy's).
    lo: f32,
    /// `D` at the latest grid time, and its vertex.
    last: (f32, Option<usize>),
}

impl Walk {
    fn new(track: usize, spacing: f32, first: Shape, from: f32) -> Self {
        Self {
            track,
            out: Walked {
                spacing,
                times: vec![from],
                pacers: Vec::new(),
                measured: 0.0,
                first: first.clone(),
            },
            reference: first,
            lo: from,
            last: (0.0, None),
        }
    }

    /// Goes on to grid time `t`, where the track's surface is `shape`,
    /// placing every copy whose crossing lies before it (at most `budget`
    /// copies in all).
    fn step(&mut self, m: &impl Motion, t: f32, shape: Shape, budget: usize) {
        loop {
            self.last = displacement(m, &self.reference, &shape);
            let d = self.last.0;
            if d < self.out.spacing || self.out.times.len() > budget || self.lo >= t {
                break;
            }
            let (time, at, (d, pacer)) = self.bisect(m, t, shape.clone());
            self.out.times.push(time);
            self.out.pacers.push(pacer);
            self.out.measured += f64::from(d);
            self.reference = at;
            self.lo = time;
        }
        self.lo = self.lo.max(t);
    }

    /// The earliest time in `(lo, hi]` found by halving at which `D` reaches
    /// the spacing, the surface there, and its displacement.
    fn bisect(
        &self,
        m: &impl Motion,
        mut hi: f32,
        mut at: Shape,
    ) -> (f32, Shape, (f32, Option<usize>)) {
        let mut lo = self.lo;
        for _ in 0..MAX_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            let s = m.shape(self.track, &m.pose(mid), mid);
            if displacement(m, &self.reference, &s).0 >= self.out.spacing {
                hi = mid;
                at = s;
            } else {
                lo = mid;
            }
        }
        let d = displacement(m, &self.reference, &at);
        (hi, at, d)
    }
}

/// The grid's times over `range`: `samples_per_second` steps a second,
/// within [`MIN_STEPS`]..=[`MAX_STEPS`] steps, both ends included.
pub fn grid(range: TimeRange, samples_per_second: f32) -> Vec<f32> {
    let n = ((range.to - range.from) * samples_per_second).ceil();
    let n = (n.max(0.0) as usize).clamp(MIN_STEPS, MAX_STEPS);
    (0..=n)
        .map(|i| range.from + (range.to - range.from) * i as f32 / n as f32)
        .collect()
}

/// Every [`BOUND_STRIDE`]th grid time (and the last) is posed to bound the
/// copies from below before the search.
pub const BOUND_STRIDE: usize = 4;

/// A count [`walk`] cannot come in under, from every [`BOUND_STRIDE`]th
/// grid time: between two copies every grid time has `D < spacing` from
/// the first of them, so two grid times at least twice the spacing apart
/// have a copy between them; a greedy chain of such times over each track
/// counts copies that must be there. The distance is the largest vertex
/// displacement for a track of one part, else the centres' (never more
/// than `D`, and a distance of its own).
pub fn fewest_copies(m: &impl Motion, tracks: &[usize], spacings: &[f32], grid: &[f32]) -> usize {
    let last = grid.len() - 1;
    let times: Vec<f32> = (0..=last)
        .filter(|&i| i % BOUND_STRIDE == 0 || i == last)
        .map(|i| grid[i])
        .collect();
    let first = m.pose(times[0]);
    let mut chains: Vec<(Shape, usize)> = tracks
        .iter()
        .map(|&k| (m.shape(k, &first, times[0]), 1))
        .collect();
    drop(first);
    for chunk in times[1..].chunks(CHUNK) {
        let poses: Vec<_> = chunk.par_iter().map(|&t| m.pose(t)).collect();
        chains.par_iter_mut().enumerate().for_each(|(i, (a, n))| {
            let (k, s) = (tracks[i], spacings[i]);
            for (&t, pose) in chunk.iter().zip(&poses) {
                let b = m.shape(k, pose, t);
                let d = if m.one_part(k) {
                    displacement(m, a, &b).0
                } else {
                    a.centre().distance(b.centre())
                };
                if d >= 2.0 * s {
                    *n += 1;
                    *a = b;
                }
            }
        });
    }
    chains.iter().map(|c| c.1).sum()
}

/// The copies of `tracks` (with their spacings, mm) by the fastest point
/// over the `grid` of times: the start, every first crossing of the spacing
/// and the end when it is not on a crossing (more than 1/1000 spacing on).
///
/// # Errors
/// More copies than `max_copies` over all the tracks: from
/// [`fewest_copies`] before the search, else as soon as the count passes it.
pub fn walk(
    m: &impl Motion,
    tracks: &[usize],
    spacings: &[f32],
    grid: &[f32],
    max_copies: usize,
) -> Result<Vec<Walked>> {
    let fewest = fewest_copies(m, tracks, spacings, grid);
    if fewest > max_copies {
        return Err(Error::max_copies(
            format!("spatial snapshot by the fastest point needs at least {fewest} copies"),
            max_copies,
            "raise {spacing_rel}, {spacing} or {max_copies}",
        ));
    }
    let (from, to) = (grid[0], grid[grid.len() - 1]);
    let first = m.pose(from);
    let mut walks: Vec<Walk> = tracks
        .iter()
        .zip(spacings)
        .map(|(&k, &s)| Walk::new(k, s, m.shape(k, &first, from), from))
        .collect();
    drop(first);
    let too_many = |walks: &[Walk]| {
        let total: usize = walks.iter().map(|w| w.out.times.len()).sum();
        (total > max_copies).then(|| {
            Error::max_copies(
                format!(
                    "spatial snapshot by the fastest point needs more than {max_copies} copies"
                ),
                max_copies,
                "raise {spacing_rel}, {spacing} or {max_copies}",
            )
        })
    };
    for chunk in grid[1..].chunks(CHUNK) {
        let poses: Vec<_> = chunk.par_iter().map(|&t| m.pose(t)).collect();
        walks.par_iter_mut().for_each(|w| {
            for (&t, pose) in chunk.iter().zip(&poses) {
                let shape = m.shape(w.track, pose, t);
                w.step(m, t, shape, max_copies);
            }
        });
        if let Some(e) = too_many(&walks) {
            return Err(e);
        }
    }
    for w in &mut walks {
        let (d, pacer) = w.last;
        if d > 1e-3 * w.out.spacing && w.out.times.last().is_some_and(|&t| t < to) {
            w.out.times.push(to);
            w.out.pacers.push(pacer);
            w.out.measured += f64::from(d);
        }
    }
    if let Some(e) = too_many(&walks) {
        return Err(e);
    }
    Ok(walks.into_iter().map(|w| w.out).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points moved by a function of time; `jump_at`: a run change there
    /// (other vertices), after which the points do not correspond.
    struct Moving<F: Fn(usize, f32) -> Vec<Vec3> + Sync> {
        points: F,
        jump_at: f32,
    }

    impl<F: Fn(usize, f32) -> Vec<Vec3> + Sync> Motion for Moving<F> {
        type Pose = f32;
        fn pose(&self, t: f32) -> f32 {
            t
        }
        fn shape(&self, track: usize, t: &f32, _: f32) -> Shape {
            Shape {
                part: usize::from(*t >= self.jump_at),
                points: (self.points)(track, *t),
            }
        }
        fn corresponds(&self, _: usize, _: usize) -> bool {
            false
        }
        fn one_part(&self, _: usize) -> bool {
            self.jump_at.is_infinite()
        }
    }

    fn range(to: f32) -> TimeRange {
        TimeRange { from: 0.0, to }
    }

    #[test]
    fn a_spinning_bar_is_spaced_by_its_tips() {
        // A bar of half-length 50 turning half a turn in 2 s about its centre.
        let m = Moving {
            points: |_, t: f32| {
                let a = std::f32::consts::FRAC_PI_2 * t;
                let tip = Vec3::new(50.0 * a.cos(), 50.0 * a.sin(), 0.0);
                vec![tip, Vec3::ZERO, -tip]
            },
            jump_at: f32::INFINITY,
        };
        let w = walk(&m, &[0], &[30.0], &grid(range(2.0), 240.0), 100).unwrap();
        let w = &w[0];
        // Chord 30 on radius 50: 2 asin(0.3) per copy, 5 whole steps in 180°.
        let step = 2.0 * (0.3f32).asin();
        let inner = (std::f32::consts::PI / step).floor() as usize;
        assert_eq!(w.times.len(), 1 + inner + 1, "{:?}", w.times);
        let tip = |t: f32| (m.points)(0, t)[0];
        for k in 1..w.times.len() - 1 {
            let d = tip(w.times[k]).distance(tip(w.times[k - 1]));
            assert!((d - 30.0).abs() < 1e-3, "copy {k}: {d}");
            assert!(w.pacers[k - 1] == Some(0) || w.pacers[k - 1] == Some(2));
        }
        assert_eq!(*w.times.last().unwrap(), 2.0);
    }

    /// The simple twin of [`walk`]: every time of a fine grid posed, a copy
    /// at the first grid time whose largest vertex displacement from the
    /// last copy reaches the spacing.
    fn dense_copies(
        points: impl Fn(f32) -> Vec<Vec3>,
        spacing: f32,
        to: f32,
        n: usize,
    ) -> Vec<f32> {
        let mut times = vec![0.0];
        let mut last = points(0.0);
        for k in 1..=n {
            let t = to * k as f32 / n as f32;
            let now = points(t);
            let d = now
                .iter()
                .zip(&last)
                .map(|(a, b)| a.distance(*b))
                .fold(0.0, f32::max);
            if d >= spacing {
                times.push(t);
                last = now;
            }
        }
        times
    }

    #[test]
    fn bisection_places_the_copies_dense_stepping_does() {
        // A bending, turning, stretching rod: points move at different speeds.
        let rod = |_: usize, t: f32| -> Vec<Vec3> {
            (0..9)
                .map(|i| {
                    let r = 10.0 * i as f32 * (1.0 + 0.3 * (3.0 * t).sin());
                    let a = 1.3 * t + 0.02 * i as f32 * (2.0 * t).cos();
                    Vec3::new(r * a.cos(), r * a.sin(), 5.0 * (t * i as f32).sin())
                })
                .collect()
        };
        let m = Moving {
            points: rod,
            jump_at: f32::INFINITY,
        };
        let w = walk(&m, &[0], &[12.0], &grid(range(3.0), 240.0), 1000).unwrap();
        let dense = dense_copies(|t| rod(0, t), 12.0, 3.0, 300_000);
        let searched = &w[0].times[..w[0].times.len() - 1];
        assert_eq!(
            searched.len(),
            dense.len(),
            "{searched:?} against {dense:?}"
        );
        // Dense stepping places each copy up to one of its 10 µs steps late,
        // and a late copy delays the next: the lateness adds up along the
        // walk, at most a few steps per copy.
        let allowed = 3e-5 * dense.len() as f32;
        for (a, b) in searched.iter().zip(&dense) {
            assert!(
                (a - b).abs() < allowed,
                "copy at {a} s, dense stepping {b} s"
            );
        }
    }

    #[test]
    fn the_first_crossing_of_a_swing_not_a_later_one() {
        // x(t) = 40 sin(2πt): out to 40, back through 0 to -40, over 1 s.
        // Spacing 30: the first crossing is on the way out.
        let x = |t: f32| 40.0 * (std::f32::consts::TAU * t).sin();
        let m = Moving {
            points: move |_, t| vec![Vec3::new(x(t), 0.0, 0.0)],
            jump_at: f32::INFINITY,
        };
        let w = walk(&m, &[0], &[30.0], &grid(range(1.0), 240.0), 100).unwrap();
        let first = (0.75f32).asin() / std::f32::consts::TAU;
        assert!((w[0].times[1] - first).abs() < 1e-4, "{:?}", w[0].times);
        // Every copy is one spacing from the one before (straight, not along).
        for k in 1..w[0].times.len() - 1 {
            let d = (x(w[0].times[k]) - x(w[0].times[k - 1])).abs();
            assert!((d - 30.0).abs() < 1e-3, "copy {k}: {d}");
        }
        // A swing of 20 never reaches a spacing of 30: one copy, and the end.
        let small = Moving {
            points: move |_, t| vec![Vec3::new(0.5 * x(t), 0.0, 0.0)],
            jump_at: f32::INFINITY,
        };
        let w = walk(&small, &[0], &[30.0], &grid(range(1.0), 240.0), 100).unwrap();
        assert_eq!(
            w[0].times.len(),
            1,
            "back where it started: {:?}",
            w[0].times
        );
    }

    #[test]
    fn frames_that_do_not_correspond_are_followed_by_their_centres() {
        // Still points, but at 0.5 s the run changes to a frame whose
        // centre is 10 further on (and whose points are others).
        let m = Moving {
            points: |_, t| {
                let x = if t >= 0.5 { 10.0 } else { 0.0 };
                vec![
                    Vec3::new(x - 100.0, 0.0, 0.0),
                    Vec3::new(x + 100.0, 0.0, 0.0),
                ]
            },
            jump_at: 0.5,
        };
        let w = walk(&m, &[0], &[5.0], &grid(range(1.0), 240.0), 100).unwrap();
        assert_eq!(w[0].times.len(), 2, "{:?}", w[0].times);
        assert!((w[0].times[1] - 0.5).abs() < 1e-5);
        assert_eq!(w[0].pacers, vec![None]);
    }

    #[test]
    fn too_many_copies_are_refused_and_the_search_is_bounded() {
        let m = Moving {
            points: |_, t| vec![Vec3::new(1000.0 * t, 0.0, 0.0)],
            jump_at: f32::INFINITY,
        };
        let err = walk(&m, &[0, 0], &[1.0, 1.0], &grid(range(1.0), 240.0), 50).unwrap_err();
        assert!(
            matches!(
                err,
                Error::Limit {
                    setting: Some("max_copies"),
                    limit: 50,
                    ..
                }
            ),
            "{err}"
        );
        // The lower bound is never above the count (and well above one copy
        // a part here), and refuses before the search.
        let g = grid(range(1.0), 240.0);
        let swing = Moving {
            points: |k, t: f32| {
                vec![Vec3::new(
                    40.0 * (std::f32::consts::TAU * t).sin() * (k + 1) as f32,
                    0.0,
                    0.0,
                )]
            },
            jump_at: f32::INFINITY,
        };
        let tracks: Vec<usize> = (0..8).collect();
        let spacings = vec![3.0; 8];
        let fewest = fewest_copies(&swing, &tracks, &spacings, &g);
        let walked: usize = walk(&swing, &tracks, &spacings, &g, 10_000)
            .unwrap()
            .iter()
            .map(|w| w.times.len())
            .sum();
        assert!(fewest <= walked && fewest > 8 * 10, "{fewest} of {walked}");
        let err = walk(&swing, &tracks, &spacings, &g, fewest - 1).unwrap_err();
        assert!(
            err.to_string()
                .contains(&format!("at least {fewest} copies")),
            "{err}"
        );
        let g = grid(range(1e6), 240.0);
        assert_eq!(g.len(), MAX_STEPS + 1);
        assert_eq!(grid(range(0.0), 240.0).len(), MIN_STEPS + 1);
    }
}
