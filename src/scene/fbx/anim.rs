//! FBX takes as clips: each node's local transform and each blend channel's
//! weight evaluated by ufbx at the file's frame rate over the take's span,
//! LINEAR between the samples (rotations slerp, as glTF's do). Channels that
//! never leave the rest pose (or the mesh's default weights) are left out.

use glam::{Quat, Vec3};

use super::{invalid, quat, vec3};
use crate::error::Result;
use crate::limits::{self, Limits};
use crate::scene::sample::{Channel, Clip, Interpolation, Property};
use crate::scene::{Mesh, Node, Part, display_name};

/// The rate a take is sampled at when the file's own is unusable.
const FALLBACK_FPS: f64 = 24.0;

/// The most samples a second (a file claiming more is sampled at this).
const MOST_FPS: f64 = 1000.0;

/// Every take as a clip, and the line saying how they were resampled.
pub(super) fn clips(
    root: &ufbx::Scene,
    nodes: &[Node],
    parts: &[Part],
    meshes: &[Mesh],
    channels: &[Vec<u32>],
    limits: &Limits,
    warnings: &mut Vec<String>,
) -> Result<(Vec<Clip>, Vec<String>)> {
    let stacks = root.anim_stacks.as_ref();
    if stacks.is_empty() {
        return Ok((Vec::new(), Vec::new()));
    }
    let fps = frame_rate(root.settings.frames_per_second, warnings);
    let mut work = 0usize;
    let mut clips = Vec::with_capacity(stacks.len());
    for (i, stack) in stacks.iter().enumerate() {
        let name = if stack.element.name.is_empty() {
            format!("take{i}")
        } else {
            display_name(&stack.element.name)
        };
        let times = sample_times(stack.time_begin, stack.time_end, fps, &name, limits)?;
        let weighted = parts
            .iter()
            .filter(|p| !channels[p.mesh].is_empty())
            .count();
        work = work.saturating_add(times.len().saturating_mul(nodes.len() + weighted));
        limits::check_count(
            work,
            limits.keyframes,
            "keyframes to sample (or more)",
            "KEYFRAMES",
        )?;
        let mut chans = transforms(root, &stack.anim, nodes, &times, &name)?;
        chans.extend(weights(
            root,
            &stack.anim,
            parts,
            meshes,
            channels,
            &times,
            &name,
        )?);
        clips.push(Clip {
            name,
            channels: chans,
            start: times[0] as f32,
            end: times[times.len() - 1] as f32,
        });
    }
    let line = format!("takes sampled at {fps} fps (LINEAR between samples)");
    Ok((clips, vec![line]))
}

/// The file's frame rate, or [`FALLBACK_FPS`] with a warning when it has none
/// that is usable.
fn frame_rate(fps: f64, warnings: &mut Vec<String>) -> f64 {
    if fps.is_finite() && fps > 0.0 && fps <= MOST_FPS {
        return fps;
    }
    warnings.push(format!(
        "the file's frame rate ({fps}) is not usable; takes are sampled at {FALLBACK_FPS} fps"
    ));
    FALLBACK_FPS
}

/// `begin`, every frame after it up to `end`, and `end`.
fn sample_times(begin: f64, end: f64, fps: f64, name: &str, limits: &Limits) -> Result<Vec<f64>> {
    if !(begin.is_finite() && end.is_finite() && end >= begin) {
        return Err(invalid(format!(
            "take '{name}' spans {begin} to {end} s, not a time range"
        )));
    }
    let frames = ((end - begin) * fps + 1e-6).floor();
    if frames + 1.0 > limits.keyframes as f64 {
        return Err(limits::exceeded(
            &format!("take '{name}' is {frames} frames long"),
            format!("{} keyframes", limits.keyframes),
            "KEYFRAMES",
        ));
    }
    let frames = frames as usize;
    let mut times: Vec<f64> = (0..=frames).map(|k| begin + k as f64 / fps).collect();
    if end - times[frames] > 1e-6 / fps {
        times.push(end);
    }
    Ok(times)
}

/// Translation, rotation and scale channels of every node that moves.
fn transforms(
    root: &ufbx::Scene,
    anim: &ufbx::Anim,
    nodes: &[Node],
    times: &[f64],
    name: &str,
) -> Result<Vec<Channel>> {
    let keys: Vec<f32> = times.iter().map(|&t| t as f32).collect();
    let mut out = Vec::new();
    for (i, (node, rest)) in root.nodes.as_ref().iter().zip(nodes).enumerate() {
        let (mut t, mut r, mut s) = (Vec::new(), Vec::<Quat>::new(), Vec::new());
        for &time in times {
            let x = ufbx::evaluate_transform(anim, node, time);
            let (tr, mut q, sc) = (vec3(x.translation), quat(x.rotation), vec3(x.scale));
            if !(tr.is_finite() && q.is_finite() && sc.is_finite() && q.length_squared() > 0.0) {
                return Err(invalid(format!(
                    "take '{name}' moves node '{}' to a transform that is not finite at {time} s",
                    rest.name
                )));
            }
            q = q.normalize();
            if r.last().is_some_and(|p| p.dot(q) < 0.0) {
                q = -q;
            }
            t.push(tr);
            r.push(q);
            s.push(sc);
        }
        let moves = |v: &[Vec3], at: Vec3| v.iter().any(|x| !x.abs_diff_eq(at, 1e-6));
        if moves(&t, rest.translation) {
            out.push(channel(i, Property::Translation, &keys, flat3(&t), 3));
        }
        if r.iter().any(|q| q.dot(rest.rotation).abs() < 1.0 - 1e-7) {
            let values = r.iter().flat_map(|q| q.to_array()).collect();
            out.push(channel(i, Property::Rotation, &keys, values, 4));
        }
        if moves(&s, rest.scale) {
            out.push(channel(i, Property::Scale, &keys, flat3(&s), 3));
        }
    }
    Ok(out)
}

fn flat3(v: &[Vec3]) -> Vec<f32> {
    v.iter().flat_map(|x| x.to_array()).collect()
}

fn channel(
    node: usize,
    property: Property,
    keys: &[f32],
    values: Vec<f32>,
    width: usize,
) -> Channel {
    Channel {
        node,
        property,
        interpolation: Interpolation::Linear,
        times: keys.to_vec(),
        values,
        width,
    }
}

/// A weights channel on every part whose mesh's blend weights move.
fn weights(
    root: &ufbx::Scene,
    anim: &ufbx::Anim,
    parts: &[Part],
    meshes: &[Mesh],
    channels: &[Vec<u32>],
    times: &[f64],
    name: &str,
) -> Result<Vec<Channel>> {
    let keys: Vec<f32> = times.iter().map(|&t| t as f32).collect();
    let all = root.blend_channels.as_ref();
    let mut out = Vec::new();
    for p in parts {
        let ids = &channels[p.mesh];
        if ids.is_empty() {
            continue;
        }
        let defaults = &meshes[p.mesh].default_weights;
        let mut values = Vec::with_capacity(times.len() * ids.len());
        for &time in times {
            for &id in ids {
                let Some(c) = all.get(id as usize) else {
                    return Err(invalid(format!(
                        "take '{name}': a blend channel is not there"
                    )));
                };
                let w = ufbx::evaluate_blend_weight(anim, c, time) as f32;
                if !w.is_finite() {
                    return Err(invalid(format!(
                        "take '{name}' gives a blend weight that is not finite at {time} s"
                    )));
                }
                values.push(w);
            }
        }
        let moves = values
            .chunks_exact(ids.len())
            .any(|ws| ws.iter().zip(defaults).any(|(a, b)| (a - b).abs() > 1e-6));
        if moves {
            out.push(channel(p.node, Property::Weights, &keys, values, ids.len()));
        }
    }
    Ok(out)
}
