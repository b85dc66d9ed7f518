//! Animation sampling, skinning and morphing on real models, with the gltf
//! crate's own accessor reader as the independent source of key values.
#![allow(clippy::needless_range_loop)] // index-parallel arrays read clearer with an index

mod common;

use common::*;
use futurist::scene::{Scene, load_path};
use glam::{Quat, Vec3};
use gltf::animation::util::ReadOutputs;

struct Keys {
    times: Vec<f32>,
    values: Vec<Vec<f32>>, // per key; CUBICSPLINE: in, value, out flattened in order
    interpolation: gltf::animation::Interpolation,
    node: usize,
    path: gltf::animation::Property,
}

fn oracle_keys(path: &std::path::Path, clip: &str) -> Keys {
    let doc = gltf::Gltf::open(path).unwrap();
    let blob = doc.blob.clone().unwrap();
    let anim = doc.animations().find(|a| a.name() == Some(clip)).unwrap();
    let ch = anim.channels().next().unwrap();
    let reader = ch.reader(|_| Some(&blob[..]));
    let times: Vec<f32> = reader.read_inputs().unwrap().collect();
    let values: Vec<Vec<f32>> = match reader.read_outputs().unwrap() {
        ReadOutputs::Translations(it) => it.map(|v| v.to_vec()).collect(),
        ReadOutputs::Scales(it) => it.map(|v| v.to_vec()).collect(),
        ReadOutputs::Rotations(r) => r.into_f32().map(|v| v.to_vec()).collect(),
        ReadOutputs::MorphTargetWeights(w) => w.into_f32().map(|v| vec![v]).collect(),
    };
    Keys {
        times,
        values,
        interpolation: ch.sampler().interpolation(),
        node: ch.target().node().index(),
        path: ch.target().property(),
    }
}

fn local(
    scene: &Scene,
    clip: usize,
    node: usize,
    t: f32,
    path: gltf::animation::Property,
) -> Vec<f32> {
    let (s, r, tr) = scene.pose(Some(clip), t).world[node].to_scale_rotation_translation();
    match path {
        gltf::animation::Property::Translation => tr.to_array().to_vec(),
        gltf::animation::Property::Scale => s.to_array().to_vec(),
        gltf::animation::Property::Rotation => {
            // q and -q are one rotation: compare with w >= 0.
            let q = if r.w < 0.0 { -r } else { r };
            q.to_array().to_vec()
        }
        _ => unreachable!(),
    }
}

fn canon(v: &[f32], path: gltf::animation::Property) -> Vec<f32> {
    if path == gltf::animation::Property::Rotation {
        let q = Quat::from_slice(v).normalize();
        let q = if q.w < 0.0 { -q } else { q };
        q.to_array().to_vec()
    } else {
        v.to_vec()
    }
}

fn close(a: &[f32], b: &[f32], tol: f32, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    if a.len() == 4 {
        // Rotations: q and -q are the same.
        let d = Quat::from_slice(a).dot(Quat::from_slice(b)).abs();
        assert!(1.0 - d <= tol, "{what}: {a:?} vs {b:?}");
        return;
    }
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tol, "{what}: {a:?} vs {b:?}");
    }
}

#[test]
fn interpolation_test_matches_the_spec_for_every_mode_and_path() {
    use gltf::animation::Interpolation as I;
    let path = data("InterpolationTest/InterpolationTest.glb");
    let scene = load_path(&path).unwrap();
    assert_eq!(scene.clips.len(), 9);
    for (ci, clip) in scene.clips.iter().enumerate() {
        let k = oracle_keys(&path, &clip.name);
        let per = if k.interpolation == I::CubicSpline {
            3
        } else {
            1
        };
        let value = |i: usize| canon(&k.values[i * per + (per / 2)], k.path);
        let raw = |i: usize, slot: usize| k.values[i * per + slot].clone();
        for i in 0..k.times.len() {
            close(
                &local(&scene, ci, k.node, k.times[i], k.path),
                &value(i),
                1e-4,
                &format!("{} at key {i}", clip.name),
            );
        }
        for i in 0..k.times.len() - 1 {
            let (t0, t1) = (k.times[i], k.times[i + 1]);
            let mid = 0.5 * (t0 + t1);
            let got = local(&scene, ci, k.node, mid, k.path);
            let want: Vec<f32> = match k.interpolation {
                I::Step => value(i),
                I::Linear if k.path == gltf::animation::Property::Rotation => {
                    let (a, b) = (Quat::from_slice(&value(i)), Quat::from_slice(&value(i + 1)));
                    let b = if a.dot(b) < 0.0 { -b } else { b };
                    canon(&(a + b).normalize().to_array(), k.path)
                }
                I::Linear => value(i)
                    .iter()
                    .zip(value(i + 1))
                    .map(|(a, b)| 0.5 * (a + b))
                    .collect(),
                I::CubicSpline => {
                    // Hermite at u = 1/2: 1/2 p0 + 1/8 dt m0 + 1/2 p1 - 1/8 dt m1.
                    let dt = t1 - t0;
                    let (p0, m0, p1, m1) = (raw(i, 1), raw(i, 2), raw(i + 1, 1), raw(i + 1, 0));
                    let v: Vec<f32> = (0..p0.len())
                        .map(|c| {
                            0.5 * p0[c] + 0.125 * dt * m0[c] + 0.5 * p1[c] - 0.125 * dt * m1[c]
                        })
                        .collect();
                    canon(&v, k.path)
                }
            };
            close(
                &got,
                &want,
                2e-4,
                &format!("{} between keys {i} and {}", clip.name, i + 1),
            );
        }
    }
}

fn max_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f32::max)
}

#[test]
fn skinned_rest_pose_reproduces_the_bind_pose_and_the_walk_moves_the_legs() {
    let scene = load_path(&data("CesiumMan/CesiumMan.glb")).unwrap();
    let part = &scene.parts[0];
    assert!(part.skin.is_some());
    let mesh = &scene.meshes[part.mesh];
    let n = mesh.positions.len();
    let clip = &scene.clips[0];
    let at = |t: f32| scene.posed_points(0, &scene.pose(Some(0), t))[..n].to_vec();
    let a = at(clip.start);
    let b = at(clip.start + 0.5 * clip.duration());
    let height = a.iter().map(|p| p.y).fold(f32::MIN, f32::max)
        - a.iter().map(|p| p.y).fold(f32::MAX, f32::min);
    assert!(
        (1.2..1.8).contains(&height),
        "CesiumMan is about 1.5 m tall, got {height}"
    );
    // Half a walk cycle apart the legs have swapped: some vertex moves > 10% of the height.
    assert!(
        max_distance(&a, &b) > 0.1 * height,
        "{}",
        max_distance(&a, &b)
    );
    // Yet the head (top 10%) moves much less than the feet (bottom 10%).
    let moved = |sel: &dyn Fn(&Vec3) -> bool| {
        a.iter()
            .zip(&b)
            .filter(|(p, _)| sel(p))
            .map(|(p, q)| p.distance(*q))
            .fold(0.0, f32::max)
    };
    let top = a.iter().map(|p| p.y).fold(f32::MIN, f32::max);
    let feet = moved(&|p: &Vec3| p.y < 0.1 * height);
    let head = moved(&|p: &Vec3| p.y > top - 0.1 * height);
    assert!(feet > 2.0 * head, "feet {feet} head {head}");

    // SimpleSkin (the glTF tutorial's skin): the first key is the bind pose,
    // and later the bottom row (all weight on the root joint) stays while the top moves.
    let skin = load_path(&data("SimpleSkin/SimpleSkin.gltf")).unwrap();
    let m = &skin.meshes[skin.parts[0].mesh];
    let n = m.positions.len();
    let c = &skin.clips[0];
    let rest = skin.posed_points(0, &skin.pose(Some(0), c.start));
    assert!(max_distance(&rest[..n], &m.positions) < 1e-5);
    let bent = skin.posed_points(0, &skin.pose(Some(0), c.start + 0.25 * c.duration()));
    for i in 0..n {
        let d = rest[i].distance(bent[i]);
        if m.positions[i].y == 0.0 {
            assert!(d < 1e-5, "bottom vertex {i} moved {d}");
        }
        if m.positions[i].y == 2.0 {
            assert!(d > 0.1, "top vertex {i} did not move");
        }
    }
}

#[test]
fn morph_weights_move_vertices_by_weighted_deltas() {
    let path = data("AnimatedMorphCube/AnimatedMorphCube.glb");
    let scene = load_path(&path).unwrap();
    let m = &scene.meshes[scene.parts[0].mesh];
    assert_eq!(m.targets.len(), 2);
    let clip = &scene.clips[0];
    let ch = &clip.channels[0];
    let world = |t: f32| scene.pose(Some(0), t).world[scene.parts[0].node];
    for t in [
        clip.start,
        clip.start + 0.3 * clip.duration(),
        clip.start + 0.7 * clip.duration(),
    ] {
        let w = ch.sample(t);
        let got = scene.posed_points(0, &scene.pose(Some(0), t));
        for i in 0..m.positions.len() {
            let want = world(t)
                .transform_point3(m.positions[i] + w[0] * m.targets[0][i] + w[1] * m.targets[1][i]);
            assert!(got[i].distance(want) < 1e-5, "t={t} vertex {i}");
        }
    }
    // Two times with different weights give different shapes.
    let a = scene.posed_points(0, &scene.pose(Some(0), clip.start + 0.25 * clip.duration()));
    let b = scene.posed_points(0, &scene.pose(Some(0), clip.start + 0.75 * clip.duration()));
    assert!(max_distance(&a, &b) > 0.05, "morph did not change the cube");
    // The weights themselves come from the file: compare with the gltf crate's reader.
    let k = oracle_keys(&path, &clip.name);
    let (t0, n) = (k.times[10], m.targets.len());
    let w = ch.sample(t0);
    let keyed: Vec<f32> = k.values[10 * n..11 * n].iter().map(|v| v[0]).collect();
    close(&w, &keyed, 1e-6, "weights at key 10");
}
