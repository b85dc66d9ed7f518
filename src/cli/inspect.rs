//! `futurist inspect`: what is in an animation file, as futurist reads it.

use std::path::Path;

use anyhow::Result;
use futurist::scene::{Part, Scene};
use glam::Vec3;

/// Bounds of all parts over a clip, sampled at 61 times (or the rest pose).
fn clip_bounds(scene: &Scene, clip: Option<usize>) -> (Vec3, Vec3) {
    let (a, b) = clip.map_or((0.0, 0.0), |c| (scene.clips[c].start, scene.clips[c].end));
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for k in 0..=60 {
        let pose = scene.pose(clip, a + (b - a) * k as f32 / 60.0);
        for p in 0..scene.parts.len() {
            for v in scene.posed_points(p, &pose) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    (lo, hi)
}

pub fn run(
    input: &Path,
    options: &futurist::scene::ReadOptions,
    json: bool,
    joints: bool,
) -> Result<i32> {
    let mut scene = futurist::scene::open(input, options)?;
    if joints {
        scene = scene.split_by_joints();
    }
    let clip = (!scene.clips.is_empty()).then_some(0);
    let (lo, hi) = if scene.parts.is_empty() {
        (Vec3::ZERO, Vec3::ZERO)
    } else {
        clip_bounds(&scene, clip)
    };
    if json {
        print_json(input, &scene, clip, lo, hi)?;
    } else {
        print_text(input, &scene, clip, lo, hi);
    }
    Ok(0)
}

/// The report as one JSON object.
fn print_json(input: &Path, scene: &Scene, clip: Option<usize>, lo: Vec3, hi: Vec3) -> Result<()> {
    let summary = json_summary(input, scene, clip, lo, hi);
    println!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}

/// What `inspect --json` prints for `input`, as a value (the studio shows it).
pub fn summary(input: &Path, options: &futurist::scene::ReadOptions) -> Result<serde_json::Value> {
    let scene = futurist::scene::open(input, options)?;
    let clip = (!scene.clips.is_empty()).then_some(0);
    let (lo, hi) = if scene.parts.is_empty() {
        (Vec3::ZERO, Vec3::ZERO)
    } else {
        clip_bounds(&scene, clip)
    };
    Ok(json_summary(input, &scene, clip, lo, hi))
}

fn json_summary(
    input: &Path,
    scene: &Scene,
    clip: Option<usize>,
    lo: Vec3,
    hi: Vec3,
) -> serde_json::Value {
    let clips: Vec<_> = scene
        .clips
        .iter()
        .enumerate()
        .map(|(i, c)| {
            serde_json::json!({
                "index": i, "name": c.name, "start": c.start, "end": c.end,
                "duration": c.duration(), "channels": c.channels.len(),
            })
        })
        .collect();
    let parts: Vec<_> = scene
        .parts
        .iter()
        .map(|p| {
            let m = &scene.meshes[p.mesh];
            let r = &m.repair;
            let solid = if r.was_closed() {
                "closed"
            } else if r.is_solid() {
                "filled"
            } else {
                "shell"
            };
            serde_json::json!({
                "name": p.name, "node": p.node, "mesh": m.name, "triangles": m.triangles.len(),
                "skinned": p.skin.is_some(), "morph_targets": m.targets.len(),
                "closed": r.was_closed(), "solid": solid, "repair": r,
            })
        })
        .collect();
    serde_json::json!({
        "input": input.display().to_string(),
        "source": scene.source,
        "skins": scene.skins.len(),
        "clips": clips, "parts": parts, "sequence": scene.sequence_summary(),
        "bounds_m": {"min": lo.to_array(), "max": hi.to_array(), "over_clip": clip},
        "warnings": scene.warnings,
    })
}

/// The report as text: clips, parts, bounds, warnings.
fn print_text(input: &Path, scene: &Scene, clip: Option<usize>, lo: Vec3, hi: Vec3) {
    println!("{}", input.display());
    println!("read as {}", scene.source.format);
    for c in &scene.source.converted {
        println!("  converted: {c}");
    }
    println!("skins: {}", scene.skins.len());
    println!("clips ({}):", scene.clips.len());
    for (i, c) in scene.clips.iter().enumerate() {
        println!(
            "  {i:>3}  {:<24} {:>7.3} .. {:>7.3} s  ({:.3} s, {} channels)",
            c.name,
            c.start,
            c.end,
            c.duration(),
            c.channels.len()
        );
    }
    println!("parts ({}):", scene.parts.len());
    for p in &scene.parts {
        print_part(scene, p);
    }
    print_sequence(scene);
    let size = hi - lo;
    println!(
        "bounds over {}: min ({:.3}, {:.3}, {:.3}) max ({:.3}, {:.3}, {:.3}) m, size {:.3} x {:.3} x {:.3} m",
        clip.map_or("the rest pose".to_string(), |c| format!(
            "clip '{}'",
            scene.clips[c].name
        )),
        lo.x,
        lo.y,
        lo.z,
        hi.x,
        hi.y,
        hi.z,
        size.x,
        size.y,
        size.z
    );
    for w in &scene.warnings {
        println!("warning: {}", super::recipe::words(w));
    }
}

/// One part's line: triangles, skin, morph targets, and how its mesh was closed.
fn print_part(scene: &Scene, p: &Part) {
    let m = &scene.meshes[p.mesh];
    let r = &m.repair;
    let state = if r.was_closed() {
        "closed".to_string()
    } else if r.is_solid() {
        format!(
            "open: {} boundary edges, {} holes filled",
            r.boundary_edges, r.holes_filled
        )
    } else {
        format!(
            "open: {} edges cannot be filled, rasterised as a shell",
            r.open_edges
        )
    };
    println!(
        "  {:<28} {:>6} triangles{}{}  {state}{}",
        p.name,
        m.triangles.len(),
        if p.skin.is_some() { ", skinned" } else { "" },
        if m.targets.is_empty() {
            String::new()
        } else {
            format!(", {} morph targets", m.targets.len())
        },
        if r.non_manifold_edges > 0 {
            format!(", {} non-manifold edges", r.non_manifold_edges)
        } else {
            String::new()
        },
    );
}

/// A mesh sequence's frames and its runs of corresponding frames.
fn print_sequence(scene: &Scene) {
    let Some(s) = scene.sequence_summary() else {
        return;
    };
    println!(
        "mesh sequence: {} frames ({} to {}) at {} fps, {} run(s) of corresponding frames:",
        s.frames,
        s.numbers[0],
        s.numbers[1],
        s.frame_rate,
        s.runs.len()
    );
    for r in &s.runs {
        let n = r.numbers[1] - r.numbers[0] + 1;
        println!(
            "  frames {:>6} to {:<6} {:>8} vertices {:>8} triangles  {}",
            r.numbers[0],
            r.numbers[1],
            r.vertices,
            r.triangles,
            if n > 1 {
                format!("{n} frames: interpolated between frames, elastic follows its points")
            } else {
                "1 frame".to_string()
            }
        );
    }
    for w in s.runs.windows(2) {
        println!(
            "  frames {} and {} differ ({} -> {} vertices): between them a copy takes the nearer frame",
            w[0].numbers[1], w[1].numbers[0], w[0].vertices, w[1].vertices
        );
    }
}
