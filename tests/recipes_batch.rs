//! Recipes, batches, previews and the everyday CLI.

mod common;

use std::path::Path;

use common::*;
use futurist::synth::glb;

fn ball(dir: &Path, name: &str, dx: f32) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        glb(&[moving_sphere(
            0.1,
            &[(0.0, [0.0; 3]), (1.0, [dx, 0.0, 0.0])],
        )]),
    )
    .unwrap();
    p
}

fn ok(args: &[&str]) -> std::process::Output {
    let o = futurist(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[test]
fn a_recipe_reproduces_the_flag_driven_result_and_save_recipe_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = ball(d, "ball.glb", 0.6);
    let a = d.join("a.stl");
    let saved = d.join("saved.toml");
    ok(&[
        "sculpt",
        input.to_str().unwrap(),
        "-o",
        a.to_str().unwrap(),
        "--count",
        "4",
        "--resolution",
        "120",
        "--min-wall",
        "0",
        "--save-recipe",
        saved.to_str().unwrap(),
        "-q",
    ]);
    let text = std::fs::read_to_string(&saved).unwrap();
    assert!(
        text.contains("count = 4") && text.contains("resolution = 120"),
        "{text}"
    );
    // The saved recipe, with a new output given on the command line (flags override).
    let b = d.join("b.stl");
    ok(&[
        "sculpt",
        "--recipe",
        saved.to_str().unwrap(),
        "-o",
        b.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "recipe did not reproduce the bytes"
    );
    // A hand-written recipe, relative paths from its folder, and an override.
    let sub = d.join("r");
    std::fs::create_dir(&sub).unwrap();
    std::fs::write(sub.join("r.toml"), "input = \"../ball.glb\"\noutput = \"c.stl\"\ntechnique = \"temporal\"\ncount = 9\nresolution = 120\nmin_wall = 0\n").unwrap();
    ok(&[
        "sculpt",
        "--recipe",
        sub.join("r.toml").to_str().unwrap(),
        "--count",
        "4",
        "-q",
    ]);
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(sub.join("c.stl")).unwrap(),
        "flags must override the recipe"
    );
    // Unknown keys are errors naming the key and its line.
    std::fs::write(
        sub.join("bad.toml"),
        "input = \"../ball.glb\"\noutput = \"x.stl\"\n\ncuont = 3\n",
    )
    .unwrap();
    let o = futurist(&["sculpt", "--recipe", sub.join("bad.toml").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("'cuont'") && err.contains("line 4"), "{err}");
}

#[test]
fn a_batch_of_twenty_with_one_bad_input_resumes_and_shards() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ball(d, "ball.glb", 0.6);
    std::fs::write(d.join("broken.glb"), b"glTF broken").unwrap();
    let mut jobs = String::from(
        "[base]\ninput = \"ball.glb\"\nresolution = 80\nmin_wall = 0\noutput = \"out/{name}.stl\"\n\n",
    );
    for k in 0..19 {
        jobs.push_str(&format!(
            "[[job]]\nname = \"ball{k}\"\ncount = {}\nfrom = 0.{}\n\n",
            1 + k % 5,
            k % 4
        ));
    }
    jobs.push_str("[[job]]\nname = \"broken\"\ninput = \"broken.glb\"\n");
    std::fs::create_dir(d.join("out")).unwrap();
    std::fs::write(d.join("jobs.toml"), jobs).unwrap();
    let file = d.join("jobs.toml");
    let o = futurist(&["batch", file.to_str().unwrap(), "--jobs", "2", "--json"]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "one bad input makes the batch fail"
    );
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let list = r["jobs"].as_array().unwrap();
    assert_eq!(list.len(), 20);
    assert_eq!(r["failed"], 1);
    let failure = list.iter().find(|j| j["status"] == "failed").unwrap();
    assert_eq!(failure["name"], "broken");
    assert!(
        failure["detail"].as_str().unwrap().contains("broken.glb"),
        "{failure}"
    );
    let files: Vec<_> = std::fs::read_dir(d.join("out"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    let manifests: Vec<_> = files
        .iter()
        .filter(|p| p.to_str().unwrap().ends_with(".manifest.json"))
        .collect();
    assert_eq!(manifests.len(), 19);
    assert_eq!(
        files
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "stl"))
            .count(),
        19
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(manifests[0]).unwrap()).unwrap();
    for k in ["input_sha256", "recipe", "seed", "futurist", "openvdb"] {
        assert!(!m[k].is_null(), "manifest lacks {k}");
    }
    assert_eq!(m["outputs"][0]["sha256"].as_str().unwrap().len(), 64);
    // --resume does nothing the second time (but the broken job, which fails again).
    let o = futurist(&["batch", file.to_str().unwrap(), "--resume", "--json"]);
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let skipped = r["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|j| j["status"] == "skipped")
        .count();
    assert_eq!(skipped, 19);
    // Shards 1/2 and 2/2 cover the batch exactly once.
    let names = |shard: &str| -> Vec<String> {
        let o = futurist(&[
            "batch",
            file.to_str().unwrap(),
            "--resume",
            "--shard",
            shard,
            "--json",
        ]);
        let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        r["jobs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|j| j["name"].as_str().unwrap().to_string())
            .collect()
    };
    let (a, b) = (names("1/2"), names("2/2"));
    assert_eq!(a.len() + b.len(), 20);
    let mut all: Vec<String> = a.into_iter().chain(b).collect();
    all.sort();
    all.dedup();
    assert_eq!(all.len(), 20);
    // Sweeps: every combination of the swept values, with {KEY} filled in.
    std::fs::write(d.join("sweep.toml"), "[base]\ninput = \"ball.glb\"\nresolution = 60\nmin_wall = 0\noutput = \"out/s-{count}-{from}.stl\"\n[sweep]\ncount = [1, 2]\nfrom = [0.0, 0.5]\n[[job]]\n").unwrap();
    let o = futurist(&["batch", d.join("sweep.toml").to_str().unwrap(), "--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    for f in ["s-1-0.0.stl", "s-2-0.0.stl", "s-1-0.5.stl", "s-2-0.5.stl"] {
        assert!(d.join("out").join(f).exists(), "{f} missing");
    }
}

#[test]
fn render_and_turntable_show_the_object() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let input = ball(d, "ball.glb", 0.0);
    let stl = d.join("b.stl");
    ok(&[
        "sculpt",
        input.to_str().unwrap(),
        "-o",
        stl.to_str().unwrap(),
        "--count",
        "1",
        "--resolution",
        "100",
        "--min-wall",
        "0",
        "-q",
    ]);
    ok(&[
        "render",
        stl.to_str().unwrap(),
        "-o",
        d.join("t.png").to_str().unwrap(),
        "--turntable",
        "4",
        "--pixels",
        "200",
    ]);
    for k in 1..=4 {
        let p = d.join(format!("t_{k:02}.png"));
        let bytes = std::fs::read(&p).unwrap();
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut buf).unwrap();
        // The ball's pixels: the object colour is warm (red > blue) and the background is not.
        let object = buf
            .chunks_exact(3)
            .filter(|c| c[0] as i32 - c[2] as i32 > 12)
            .count();
        let frac = object as f64 / (200.0 * 200.0);
        assert!((0.05..0.3).contains(&frac), "view {k}: {frac}");
    }
}

#[test]
fn help_completions_man_and_json() {
    for cmd in ["inspect", "sculpt", "check", "demo", "batch", "render"] {
        let o = ok(&[cmd, "--help"]);
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("Example"),
            "{cmd} --help has no example"
        );
    }
    let o = ok(&["completions", "bash"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("futurist"));
    let o = ok(&["man"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains(".TH"));
    let dir = tempfile::tempdir().unwrap();
    let input = ball(dir.path(), "ball.glb", 0.3);
    let out = dir.path().join("x.stl");
    let o = ok(&[
        "sculpt",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--count",
        "2",
        "--resolution",
        "80",
        "--min-wall",
        "0",
        "--json",
        "--pieces",
    ]);
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        r["report"]["mesh"]["bodies"], 2,
        "two copies 0.3 m apart, 0.2 m across"
    );
    assert_eq!(futurist(&["sculpt"]).status.code(), Some(2));
}

#[test]
fn a_composition_places_several_sculptures_in_one_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ball(d, "ball.glb", 0.0);
    ball(d, "moving.glb", 0.6);
    std::fs::write(
        d.join("crowd.toml"),
        "output = \"crowd.stl\"\nresolution = 100\nmin_wall = 0\ncount = 1\nsize = 20\n\n[[place]]\ninput = \"ball.glb\"\n\n[[place]]\ninput = \"moving.glb\"\ncount = 3\nsize = 40\noffset = [50, 0, 0]\nrotate_z = 90\n",
    )
    .unwrap();
    ok(&[
        "sculpt",
        "--recipe",
        d.join("crowd.toml").to_str().unwrap(),
        "-q",
    ]);
    let o = ok(&[
        "check",
        d.join("crowd.stl").to_str().unwrap(),
        "--json",
        "--min-wall",
        "0",
    ]);
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The still ball, and the moving one's three copies joined into one
    // piece (each placed sculpture is bridged on its own).
    assert_eq!(r["mesh"]["bodies"], 2, "{r}");
    // The second, turned 90°, runs along y: 40 mm long there; x spans from -10 to 50 + its radius.
    let ext = |k: usize| {
        r["mesh"]["bbox_max"][k].as_f64().unwrap() - r["mesh"]["bbox_min"][k].as_f64().unwrap()
    };
    assert!((ext(1) - 40.0).abs() < 1.0, "y extent {}", ext(1));
    assert!(ext(0) > 60.0 && ext(0) < 70.0, "x extent {}", ext(0));
}

/// The library reads a recipe as the command line does: the recipe file,
/// and the recipe `--save-recipe` wrote, sculpted through
/// `Recipe::sculpt` give the command line's bytes.
#[test]
fn a_recipe_loaded_by_the_library_makes_the_command_line_s_bytes() {
    use futurist::sculpt::recipe::Recipe;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ball(d, "ball.glb", 0.6);
    let text = "input = \"ball.glb\"\noutput = \"cli.stl\"\ntechnique = \"spatial\"\nspacing_rel = 1\nresolution = 100\nmin_wall = \"0\"\nbridge = true\n";
    std::fs::write(d.join("r.toml"), text).unwrap();
    let saved = d.join("saved.toml");
    ok(&[
        "sculpt",
        "--recipe",
        d.join("r.toml").to_str().unwrap(),
        "--save-recipe",
        saved.to_str().unwrap(),
        "-q",
    ]);
    let cli = std::fs::read(d.join("cli.stl")).unwrap();
    for (k, text) in [text.to_string(), std::fs::read_to_string(&saved).unwrap()]
        .iter()
        .enumerate()
    {
        let recipe = Recipe::from_toml(text, d).unwrap();
        assert_eq!(recipe.output, vec![d.join("cli.stl")]);
        let sculpture = recipe.sculpt(&futurist::progress::Progress::new()).unwrap();
        let out = d.join(format!("lib{k}.stl"));
        sculpture.write(&out).unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), cli, "recipe {k}:\n{text}");
    }
    // What the command line saved names every setting, defaults included.
    let saved = std::fs::read_to_string(&saved).unwrap();
    for line in [
        "spacing_rel = 1.0",
        "bridge = true",
        "bridge_radius = 1.5",
        "size = 100.0",
    ] {
        assert!(saved.contains(line), "{line} missing:\n{saved}");
    }
}

/// A flag given over a recipe replaces the recipe's way of saying the same
/// thing (`--every` over `count`); both in one recipe are refused, named
/// by their flags.
#[test]
fn a_flag_over_a_recipe_replaces_its_alternative() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ball(d, "ball.glb", 0.6);
    let r = d.join("r.toml");
    std::fs::write(
        &r,
        "input = \"ball.glb\"\noutput = \"a.stl\"\ncount = 9\nresolution = 60\nmin_wall = 0\n",
    )
    .unwrap();
    let o = ok(&[
        "sculpt",
        "--recipe",
        r.to_str().unwrap(),
        "--every",
        "0.5",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["report"]["stamps"].as_array().unwrap().len(), 3, "{v}");
    std::fs::write(
        &r,
        "input = \"ball.glb\"\noutput = \"a.stl\"\ncount = 9\nevery = 0.5\n",
    )
    .unwrap();
    let o = futurist(&["sculpt", "--recipe", r.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--every cannot be used with --count"), "{err}");
}
