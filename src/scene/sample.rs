//! Animation clips and their sampling, as the glTF 2.0 spec defines it
//! (Appendix C): STEP holds, LINEAR lerps (rotations slerp along the shorter
//! arc), CUBICSPLINE is a Hermite spline with tangents scaled by the key
//! interval. Before the first key the first value holds; after the last, the last.

use glam::Quat;

/// Which node property a channel drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Property {
    /// Vec3 translation.
    Translation,
    /// Unit quaternion rotation (x, y, z, w).
    Rotation,
    /// Vec3 scale.
    Scale,
    /// Morph target weights.
    Weights,
}

/// Keyframe interpolation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "UPPERCASE")]
pub enum Interpolation {
    /// Hold the previous key.
    Step,
    /// Linear (slerp for rotations).
    Linear,
    /// Cubic Hermite spline with in/out tangents.
    CubicSpline,
}

/// One animated property of one node.
#[derive(Debug, Clone)]
pub struct Channel {
    /// Target node.
    pub node: usize,
    /// Target property.
    pub property: Property,
    /// Interpolation mode.
    pub interpolation: Interpolation,
    /// Key times, strictly increasing (validated at load).
    pub times: Vec<f32>,
    /// Values: `width` floats per key, or `3 * width` (in-tangent, value,
    /// out-tangent) for CUBICSPLINE.
    pub values: Vec<f32>,
    /// Floats per value (3, 4, or the morph target count).
    pub width: usize,
}

/// A named animation.
#[derive(Debug, Clone)]
pub struct Clip {
    /// Name, or `clip<i>` when the file has none.
    pub name: String,
    /// Channels.
    pub channels: Vec<Channel>,
    /// First key time over all channels (seconds).
    pub start: f32,
    /// Last key time over all channels (seconds).
    pub end: f32,
}

impl Clip {
    /// Length in seconds, `end - start`.
    pub fn duration(&self) -> f32 {
        self.end - self.start
    }
}

impl Channel {
    fn value(&self, key: usize) -> &[f32] {
        let w = self.width;
        match self.interpolation {
            Interpolation::CubicSpline => &self.values[(3 * key + 1) * w..(3 * key + 2) * w],
            _ => &self.values[key * w..(key + 1) * w],
        }
    }

    fn tangent(&self, key: usize, out: bool) -> &[f32] {
        let w = self.width;
        let slot = if out { 2 } else { 0 };
        &self.values[(3 * key + slot) * w..(3 * key + slot + 1) * w]
    }

    /// Samples the channel at time `t`.
    pub fn sample(&self, t: f32) -> Vec<f32> {
        let n = self.times.len();
        if n == 1 || t <= self.times[0] {
            return self.value(0).to_vec();
        }
        if t >= self.times[n - 1] {
            return self.value(n - 1).to_vec();
        }
        // Largest k with times[k] <= t.
        let k = self.times.partition_point(|&x| x <= t) - 1;
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let dt = t1 - t0;
        let u = ((t - t0) / dt).clamp(0.0, 1.0);
        match self.interpolation {
            Interpolation::Step => self.value(k).to_vec(),
            Interpolation::Linear => {
                let (a, b) = (self.value(k), self.value(k + 1));
                if self.property == Property::Rotation {
                    let qa = Quat::from_slice(a).normalize();
                    let qb = Quat::from_slice(b).normalize();
                    qa.slerp(qb, u).to_array().to_vec()
                } else {
                    a.iter().zip(b).map(|(x, y)| x + (y - x) * u).collect()
                }
            }
            Interpolation::CubicSpline => {
                let (p0, m0) = (self.value(k), self.tangent(k, true));
                let (p1, m1) = (self.value(k + 1), self.tangent(k + 1, false));
                let (u2, u3) = (u * u, u * u * u);
                let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
                let h10 = u3 - 2.0 * u2 + u;
                let h01 = -2.0 * u3 + 3.0 * u2;
                let h11 = u3 - u2;
                let mut v: Vec<f32> = (0..self.width)
                    .map(|i| h00 * p0[i] + h10 * dt * m0[i] + h01 * p1[i] + h11 * dt * m1[i])
                    .collect();
                if self.property == Property::Rotation {
                    let q = Quat::from_slice(&v).normalize();
                    v = q.to_array().to_vec();
                }
                v
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ch(interp: Interpolation, times: Vec<f32>, values: Vec<f32>) -> Channel {
        Channel {
            node: 0,
            property: Property::Translation,
            interpolation: interp,
            times,
            values,
            width: 1,
        }
    }

    #[test]
    fn step_linear_cubic_match_the_spec() {
        let s = ch(Interpolation::Step, vec![0.0, 1.0], vec![2.0, 4.0]);
        assert_eq!(s.sample(0.99), vec![2.0]);
        assert_eq!(s.sample(1.0), vec![4.0]);
        let l = ch(Interpolation::Linear, vec![0.0, 2.0], vec![2.0, 4.0]);
        assert_eq!(l.sample(0.5), vec![2.5]);
        assert_eq!(l.sample(-1.0), vec![2.0]);
        assert_eq!(l.sample(9.0), vec![4.0]);
        // Hermite with zero tangents is smoothstep; with unit slope tangents over
        // an interval of 2 the cubic is the straight line x = t.
        let c = ch(
            Interpolation::CubicSpline,
            vec![0.0, 2.0],
            vec![0.0, 0.0, 0.0, 0.0, 2.0, 0.0],
        );
        assert!((c.sample(0.5)[0] - 2.0 * (3.0 * 0.0625 - 2.0 * 0.015625)).abs() < 1e-6);
        let line = ch(
            Interpolation::CubicSpline,
            vec![0.0, 2.0],
            vec![1.0, 0.0, 1.0, 1.0, 2.0, 1.0],
        );
        for t in [0.3f32, 1.0, 1.7] {
            assert!((line.sample(t)[0] - t).abs() < 1e-5, "t={t}");
        }
    }
}
