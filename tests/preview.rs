//! Styled previews (`--preview-style`, `render --preview-style`): see-through
//! shows the copy behind, edges inks the crease where two copies meet and
//! nowhere on one, both the same bytes every run. Measured in pixels.

mod common;

use common::*;
use futurist::colour::Colouring;
use futurist::progress::Progress;
use futurist::render::{Image, Style, Subject, View, render_coloured, render_styled};
use futurist::sculpt::{Detail, Sculpture, Settings, Technique, sculpt};
use futurist::synth::{Object, glb};
use futurist::technique::temporal;

/// A ball of radius 0.1 m moving `metres` along +x in a second.
fn ball(metres: f32) -> Vec<Object> {
    vec![moving_sphere(
        0.1,
        &[(0.0, [0.0; 3]), (1.0, [metres, 0.0, 0.0])],
    )]
}

/// `copies` temporal copies at 80 voxels, coloured by time from red to blue.
fn settings(copies: usize, colour: Colouring) -> Settings {
    Settings {
        technique: Technique::Temporal(temporal::Settings {
            steps: temporal::Steps::Count(copies),
            ..temporal::Settings::default()
        }),
        detail: Detail::Resolution(80),
        colour,
        palette: "#ff0000,#0000ff".into(),
        ..geometry_only()
    }
}

fn run(objects: &[Object], s: &Settings) -> Sculpture {
    let scene = futurist::scene::load_slice(&glb(objects), None).unwrap();
    sculpt(&scene, s, &Progress::new()).unwrap()
}

fn styled(s: &Sculpture, style: Style, view: &View) -> Image {
    let (mesh, colours) = s.preview().unwrap();
    let subject = Subject::with(&mesh, colours.as_deref(), &s.copies);
    render_styled(&subject, style, view).unwrap()
}

fn pixel(img: &Image, x: usize, y: usize) -> [f64; 3] {
    let k = (y * img.size as usize + x) * 3;
    [0, 1, 2].map(|c| f64::from(img.rgb[k + c]))
}

/// Pixels no shading reaches but the ink (every lit channel is above 36).
fn inked(img: &Image) -> Vec<(usize, usize)> {
    let n = img.size as usize;
    (0..n * n)
        .filter(|&k| img.rgb[k * 3..k * 3 + 3].iter().all(|&v| v < 30))
        .map(|k| (k % n, k / n))
        .collect()
}

#[test]
fn see_through_shows_the_copy_behind_the_near_one() {
    // Two copies 0.15 m apart on the line of sight (the camera looks from
    // +x): the near one (t = 1, blue) hides the far one (t = 0, red).
    let s = run(&ball(0.15), &settings(2, Colouring::Time));
    assert_eq!(s.copies.layers.len(), 2, "one layer per copy");
    assert_eq!(s.copies.layers[0].colour, [255, 0, 0], "time order");
    let view = View {
        pixels: 160,
        azimuth: 90.0,
        elevation: 0.0,
    };
    let (mesh, colours) = s.preview().unwrap();
    let opaque = render_coloured(&mesh, colours.as_deref(), &view).unwrap();
    let see = styled(&s, Style::SeeThrough, &view);
    // The discs' middle: (2 x 0.1 m) of (0.35 m x 100 / 0.35 ...) is 57 mm
    // across; a square of 11 pixels around the centre lies well inside.
    let (mut red_opaque, mut red_see, mut n) = (0.0, 0.0, 0.0);
    for y in 75..86 {
        for x in 75..86 {
            let (o, t) = (pixel(&opaque, x, y), pixel(&see, x, y));
            assert!(
                o[2] > o[0] + 40.0,
                "opaque shows the near, blue copy: {o:?}"
            );
            red_opaque += o[0];
            red_see += t[0];
            n += 1.0;
        }
    }
    let (red_opaque, red_see) = (red_opaque / n, red_see / n);
    assert!(
        red_opaque < 20.0,
        "opaque: no red behind blue ({red_opaque})"
    );
    assert!(
        red_see > red_opaque + 30.0,
        "see-through: the far red copy shows ({red_see} against {red_opaque})"
    );
    assert!(see.covered > 0 && see.covered == opaque.covered);
}

#[test]
fn edges_ink_the_crease_of_two_copies_and_nothing_on_one() {
    // The camera looks along +y (front, level): the crease of two balls of
    // radius R whose centres are D apart along x is a circle of radius
    // sqrt(R² - D²/4) in the plane halfway between them, seen edge-on as a
    // vertical line through the picture's centre.
    let view = View {
        pixels: 300,
        azimuth: 0.0,
        elevation: 0.0,
    };
    let two = run(&ball(0.15), &settings(2, Colouring::None));
    let ink = inked(&styled(&two, Style::Edges, &view));
    let (lo, hi) = two.mesh.bounds();
    let radius = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f32>().sqrt() * 0.5;
    let px_per_mm = 300.0 / (2.3 * radius);
    // Print frame: 0.35 m is 100 mm.
    let (r, d) = (0.1 * 100.0 / 0.35, 0.15 * 100.0 / 0.35);
    let crease = 2.0 * (r * r - d * d / 4.0f32).sqrt() * px_per_mm;
    assert!(ink.len() as f32 > crease, "{} inked pixels", ink.len());
    for &(x, _) in &ink {
        assert!(
            (x as f32 + 0.5 - 150.0).abs() <= 3.0,
            "ink off the crease at x = {x}"
        );
    }
    let rows = ink.iter().map(|p| p.1).max().unwrap() - ink.iter().map(|p| p.1).min().unwrap();
    assert!(
        (rows as f32) > 0.85 * crease && (rows as f32) < 1.05 * crease,
        "the ink spans {rows} rows, the crease {crease:.1}"
    );
    // Opaque draws no ink there: the lines are the style's.
    assert!(inked(&styled(&two, Style::Opaque, &view)).is_empty());
    let one = run(&ball(0.15), &settings(1, Colouring::None));
    assert_eq!(one.copies.layers.len(), 1);
    assert!(
        inked(&styled(&one, Style::Edges, &view)).is_empty(),
        "one copy, no crease"
    );
}

#[test]
fn styled_previews_are_the_same_bytes_every_run() {
    let view = View {
        pixels: 120,
        ..View::default()
    };
    let s = settings(3, Colouring::None);
    let (a, b) = (run(&ball(0.3), &s), run(&ball(0.3), &s));
    for style in [Style::SeeThrough, Style::Edges] {
        let (pa, pb) = (styled(&a, style, &view), styled(&b, style, &view));
        assert_eq!(
            pa.png_bytes().unwrap(),
            pb.png_bytes().unwrap(),
            "{style:?}"
        );
    }
    // Opaque is the plain preview, byte for byte.
    let (mesh, _) = a.preview().unwrap();
    assert_eq!(
        styled(&a, Style::Opaque, &view).rgb,
        futurist::render::render(&mesh, &view).unwrap().rgb
    );
}

#[test]
fn the_command_line_takes_the_style_for_sculpt_and_render() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("ball.glb");
    std::fs::write(&input, glb(&ball(0.15))).unwrap();
    let p = |name: &str| dir.path().join(name).display().to_string();
    let input = input.display().to_string();
    let base = [
        "sculpt",
        &input,
        "-o",
        &p("b.stl"),
        "--count",
        "2",
        "--resolution",
        "60",
    ];
    let out = futurist(
        &[
            &base[..],
            &["--preview", &p("see.png"), "--preview-style", "see-through"],
        ]
        .concat(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let refused = futurist(&[&base[..], &["--preview-style", "edges"]].concat());
    assert!(
        !refused.status.success(),
        "a style without a preview is refused"
    );
    let bad = futurist(
        &[
            &base[..],
            &["--preview", &p("x.png"), "--preview-style", "glass"],
        ]
        .concat(),
    );
    assert!(!bad.status.success() && !std::path::Path::new(&p("x.png")).exists());
    // `render` of the plain mesh: see-through works; edges says what it cannot do.
    let opaque = futurist(&["render", &p("b.stl"), "-o", &p("o.png"), "--pixels", "100"]);
    assert!(opaque.status.success());
    let see = futurist(&[
        "render",
        &p("b.stl"),
        "-o",
        &p("s.png"),
        "--pixels",
        "100",
        "--style",
        "see-through",
    ]);
    assert!(
        see.status.success(),
        "{}",
        String::from_utf8_lossy(&see.stderr)
    );
    let edges = futurist(&[
        "render",
        &p("b.stl"),
        "-o",
        &p("e.png"),
        "--pixels",
        "100",
        "--preview-style",
        "edges",
    ]);
    assert!(edges.status.success());
    assert!(String::from_utf8_lossy(&edges.stderr).contains("edges needs copies"));
    let read = |n: &str| std::fs::read(p(n)).unwrap();
    assert_ne!(
        read("s.png"),
        read("o.png"),
        "see-through differs from opaque"
    );
    assert_eq!(
        read("e.png"),
        read("o.png"),
        "edges without copies is the opaque picture"
    );
    assert_ne!(read("see.png"), Vec::<u8>::new());
    // A file of several parts (two time bands in a 3MF): edges inks where
    // they meet, and says nothing.
    let bands = ["--colour", "bands", "--bands", "2", "-o", &p("bands.3mf")];
    let made = futurist(&[&base[..2], &bands[..], &base[4..]].concat());
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let args = [
        "render",
        &p("bands.3mf"),
        "-o",
        &p("be.png"),
        "--pixels",
        "200",
        "--style",
        "edges",
    ];
    let parts = futurist(&args);
    assert!(parts.status.success() && parts.stderr.is_empty());
    let png = png::Decoder::new(std::io::Cursor::new(read("be.png")));
    let mut reader = png.read_info().unwrap();
    let mut rgb = vec![0; reader.output_buffer_size().unwrap()];
    reader.next_frame(&mut rgb).unwrap();
    let ink = rgb
        .chunks_exact(3)
        .filter(|c| c.iter().all(|&v| v < 30))
        .count();
    assert!(ink > 20, "{ink} inked pixels between the bands");
}

#[test]
fn a_batch_cards_preview_is_see_through_past_eight_copies() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("ball.glb"), glb(&ball(0.5))).unwrap();
    let jobs = "[base]\ninput = \"ball.glb\"\nresolution = 60\noutput = \"out/{name}.stl\"\n\
                preview = \"out/{name}.png\"\n\
                [[job]]\nname = \"nine\"\ncount = 9\n\
                [[job]]\nname = \"eight\"\ncount = 8\n\
                [[job]]\nname = \"nine-opaque\"\ncount = 9\npreview_style = \"opaque\"\n";
    std::fs::write(dir.path().join("jobs.toml"), jobs).unwrap();
    let p = |name: &str| dir.path().join(name).display().to_string();
    let out = futurist(&["batch", &p("jobs.toml")]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The same sculptures by `sculpt`, in each style.
    let lone = |count: &str, style: &str| {
        let png = p(&format!("{count}-{style}.png"));
        let stl = p(&format!("{count}-{style}.stl"));
        let args = [
            "sculpt",
            &p("ball.glb"),
            "-o",
            &stl,
            "--resolution",
            "60",
            "--count",
            count,
        ];
        let o = futurist(&[&args[..], &["--preview", &png, "--preview-style", style]].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(png).unwrap()
    };
    let card = |name: &str| std::fs::read(p(&format!("out/{name}.png"))).unwrap();
    assert_eq!(
        card("nine"),
        lone("9", "see-through"),
        "nine copies: see-through"
    );
    assert_eq!(
        card("nine-opaque"),
        lone("9", "opaque"),
        "the recipe's style wins"
    );
    assert_eq!(card("eight"), lone("8", "opaque"), "eight copies: opaque");
    assert_ne!(card("nine"), card("nine-opaque"));
}
