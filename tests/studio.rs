//! `futurist studio`: its security over plain HTTP (token, Host, Origin,
//! files, limits, bodies, a flood of previews) and its page in a real
//! browser (Debian's Chromium, headless, WebGL through SwiftShader, driven
//! over the DevTools protocol): a preview's view shows the body count the
//! library reports, and an export's recipe sculpts the exported STL again,
//! byte for byte.

mod common;

use common::{SKIP_BROWSER, chromium};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_futurist");

fn cesium() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/CesiumMan/CesiumMan.glb")
}

/// A running `futurist studio`, stopped (by its process id) when dropped.
struct Studio {
    child: Child,
    port: u16,
    token: String,
}

impl Drop for Studio {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Studio {
    fn start(args: &[&std::ffi::OsStr]) -> Studio {
        let mut child = Command::new(BIN)
            .arg("studio")
            .args(args)
            .args(["--port", "0", "--quiet"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("futurist studio starts");
        let mut line = String::new();
        let stdout = child.stdout.take().expect("stdout");
        BufReader::new(stdout)
            .read_line(&mut line)
            .expect("address line");
        let rest = line
            .trim()
            .strip_prefix("http://127.0.0.1:")
            .unwrap_or_else(|| panic!("address line: {line:?}"));
        let (port, token) = rest.split_once("/?token=").expect("port and token");
        Studio {
            child,
            port: port.parse().expect("port"),
            token: token.to_string(),
        }
    }

    fn url(&self) -> String {
        format!("http://127.0.0.1:{}/?token={}", self.port, self.token)
    }

    /// One request; returns the status and the body.
    fn http(
        &self,
        method: &str,
        path: &str,
        headers: &[(&str, String)],
        body: &str,
    ) -> (u16, String) {
        let (status, _, body) = self.raw(method, path, headers, body);
        (status, String::from_utf8_lossy(&body).into_owned())
    }

    /// One request; returns the status, the response's head and its body.
    fn raw(
        &self,
        method: &str,
        path: &str,
        headers: &[(&str, String)],
        body: &str,
    ) -> (u16, String, Vec<u8>) {
        let mut s = TcpStream::connect(("127.0.0.1", self.port)).expect("connect");
        s.set_read_timeout(Some(Duration::from_secs(120))).ok();
        let mut req = format!(
            "{method} {path} HTTP/1.1\r\nConnection: close\r\nContent-Length: {}\r\n",
            body.len()
        );
        if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
            req.push_str(&format!("Host: 127.0.0.1:{}\r\n", self.port));
        }
        for (k, v) in headers {
            req.push_str(&format!("{k}: {v}\r\n"));
        }
        if !body.is_empty() {
            req.push_str("Content-Type: application/json\r\n");
        }
        req.push_str("\r\n");
        s.write_all(req.as_bytes()).expect("send");
        s.write_all(body.as_bytes()).expect("send body");
        let mut out = Vec::new();
        let _ = s.read_to_end(&mut out);
        let at = out.windows(4).position(|w| w == b"\r\n\r\n");
        let (head, body) = match at {
            Some(at) => (&out[..at], out[at + 4..].to_vec()),
            None => (&out[..], Vec::new()),
        };
        let head = String::from_utf8_lossy(head).into_owned();
        let status = head
            .split(' ')
            .nth(1)
            .and_then(|c| c.parse().ok())
            .unwrap_or_else(|| panic!("no status in {head:?}"));
        (status, head, body)
    }

    fn with_token(&self) -> Vec<(&'static str, String)> {
        vec![("x-futurist-token", self.token.clone())]
    }

    fn post(&self, path: &str, body: &serde_json::Value) -> (u16, String) {
        self.http("POST", path, &self.with_token(), &body.to_string())
    }
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    out.sort();
    out
}

#[test]
fn refuses_what_it_must_and_writes_nothing() {
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("out");
    let s = Studio::start(&[
        cesium().as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--max-voxels".as_ref(),
        "2000000".as_ref(),
    ]);
    let t = s.with_token();
    assert_eq!(s.http("GET", "/api/schema", &[], "").0, 401, "no token");
    assert_eq!(
        s.http(
            "GET",
            "/api/schema",
            &[("x-futurist-token", "0".repeat(32))],
            ""
        )
        .0,
        401
    );
    let (ok, schema) = s.http("GET", "/api/schema", &t, "");
    assert_eq!(ok, 200);
    let schema: serde_json::Value = serde_json::from_str(&schema).expect("schema json");
    assert_eq!(
        schema,
        futurist::sculpt::schema::to_json(),
        "the library's schema"
    );
    let query = format!("/api/schema?token={}", s.token);
    assert_eq!(s.http("GET", &query, &[], "").0, 200, "token in the query");
    let evil_host = [t[0].clone(), ("Host", format!("evil.example:{}", s.port))];
    assert_eq!(
        s.http("GET", "/api/schema", &evil_host, "").0,
        403,
        "bad Host"
    );
    let foreign = [t[0].clone(), ("Origin", "http://evil.example".to_string())];
    assert_eq!(
        s.http("GET", "/api/schema", &foreign, "").0,
        403,
        "foreign Origin"
    );
    let own = [
        t[0].clone(),
        ("Origin", format!("http://127.0.0.1:{}", s.port)),
    ];
    assert_eq!(s.http("GET", "/api/schema", &own, "").0, 200, "own Origin");
    let client = "flood-0";
    let ask = |settings: serde_json::Value, file: &str| serde_json::json!({"client": client, "file": file, "settings": settings});
    for file in ["../../Cargo.toml", "/etc/passwd", "CesiumMan.fbx"] {
        let (code, _) = s.post("/api/preview", &ask(serde_json::json!({}), file));
        assert_eq!(code, 403, "{file}");
        let (code, _) = s.http("GET", &format!("/api/inspect?file={file}"), &t, "");
        assert_eq!(code, 403, "{file}");
    }
    let (code, body) = s.post(
        "/api/preview",
        &ask(serde_json::json!({"max_voxels": "3000000"}), ""),
    );
    assert_eq!(code, 422, "{body}");
    assert!(body.contains("max_voxels"), "{body}");
    // One more copy than the library's default for the (default) technique.
    let default_copies = futurist::sculpt::schema::find("max_copies")
        .and_then(|m| m.default_for(futurist::technique::Kind::default()))
        .and_then(|d| d.parse::<u64>().ok())
        .expect("max_copies has a default");
    let more = (default_copies + 1).to_string();
    let (code, _) = s.post(
        "/api/preview",
        &ask(serde_json::json!({"max_copies": more}), ""),
    );
    assert_eq!(
        code, 422,
        "max_copies above the default the command line keeps"
    );
    let (code, body) = s.post(
        "/api/validate",
        &ask(serde_json::json!({"count": "0", "size": "-2"}), ""),
    );
    assert_eq!(code, 422);
    assert!(
        body.contains("\"key\":\"count\"") && body.contains("\"key\":\"size\""),
        "{body}"
    );
    let (code, _) = s.post(
        "/api/preview",
        &ask(serde_json::json!({"output": "/tmp/x.stl"}), ""),
    );
    assert_eq!(code, 422, "the page names no files");
    let sweep = |sweep: serde_json::Value| serde_json::json!({"client": client, "settings": {}, "sweep": sweep});
    let three_keys = sweep(serde_json::json!({"count": [2], "size": [50], "seed": [1]}));
    assert_eq!(s.post("/api/sweep", &three_keys).0, 400, "one or two keys");
    let many: Vec<String> = (1..=13).map(|n| n.to_string()).collect();
    assert_eq!(
        s.post("/api/sweep", &sweep(serde_json::json!({"count": many})))
            .0,
        400
    );
    let (code, body) = s.post(
        "/api/sweep",
        &sweep(serde_json::json!({"count": ["2", "0"]})),
    );
    assert_eq!(code, 422, "a refused cell: {body}");
    let huge = serde_json::json!({"client": client, "settings": {"clip": "x".repeat(100_000)}});
    assert_eq!(s.post("/api/validate", &huge).0, 413, "a bounded body");
    let export = |name: &str| serde_json::json!({"client": client, "settings": {}, "name": name, "formats": ["stl"]});
    assert_eq!(s.post("/api/export", &export("../escape")).0, 400);
    let over = serde_json::json!({"client": client, "settings": {"max_voxels": 9000000}, "name": "x", "formats": ["stl"]});
    assert_eq!(s.post("/api/export", &over).0, 422);
    assert_eq!(files_under(&out), Vec::<PathBuf>::new(), "nothing written");
    assert!(!tmp.path().join("escape.stl").exists());
    flood(&s);
    assert_eq!(
        files_under(&out),
        Vec::<PathBuf>::new(),
        "previews write nothing"
    );
}

/// 50 previews at once from two pages: at most one preview per page runs
/// at a time, at most two jobs in all, and the server answers meanwhile.
fn flood(s: &Studio) {
    let settings = serde_json::json!({"count": "2", "resolution": "40"});
    let statuses: Vec<(usize, u16)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..50)
            .map(|k| {
                let body =
                    serde_json::json!({"client": format!("page-{}", k % 2), "settings": settings});
                scope.spawn(move || (k % 2, s.post("/api/preview", &body).0))
            })
            .collect();
        std::thread::sleep(Duration::from_millis(200));
        let (code, _) = s.http("GET", "/api/schema", &s.with_token(), "");
        assert_eq!(code, 200, "answers during the flood");
        handles
            .into_iter()
            .map(|h| h.join().expect("request"))
            .collect()
    });
    for page in 0..2 {
        let own: Vec<u16> = statuses
            .iter()
            .filter(|(p, _)| *p == page)
            .map(|(_, c)| *c)
            .collect();
        assert!(own.iter().all(|c| [200, 409, 503].contains(c)), "{own:?}");
        assert!(own.contains(&200), "the page's latest preview ran: {own:?}");
    }
    let (code, jobs) = s.http("GET", "/api/jobs", &s.with_token(), "");
    assert_eq!(code, 200);
    let jobs: serde_json::Value = serde_json::from_str(&jobs).expect("jobs json");
    assert_eq!(jobs["running"], 0, "{jobs}");
    assert_eq!(jobs["peak_previews_per_page"], 1, "{jobs}");
    let peak = jobs["peak_running"].as_u64().unwrap_or(99);
    assert!((1..=2).contains(&peak), "{jobs}");
}

#[test]
fn folders_offer_their_animations_only() {
    let tmp = tempfile::tempdir().expect("tmp");
    let root = tmp.path().join("anims");
    std::fs::create_dir_all(root.join("sub")).expect("dirs");
    std::fs::copy(cesium(), root.join("sub/walk.glb")).expect("copy");
    std::fs::write(tmp.path().join("secret.glb"), b"not yours").expect("secret");
    std::os::unix::fs::symlink(tmp.path().join("secret.glb"), root.join("link.glb")).expect("link");
    std::fs::write(root.join("notes.txt"), b"not an animation").expect("notes");
    let out = tmp.path().join("out");
    let s = Studio::start(&[root.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    let (code, studio) = s.http("GET", "/api/studio", &s.with_token(), "");
    assert_eq!(code, 200);
    let studio: serde_json::Value = serde_json::from_str(&studio).expect("json");
    assert_eq!(
        studio["files"],
        serde_json::json!(["sub/walk.glb"]),
        "{studio}"
    );
    for file in [
        "link.glb",
        "../secret.glb",
        "notes.txt",
        "sub/../../secret.glb",
    ] {
        let (code, _) = s.http(
            "GET",
            &format!("/api/inspect?file={file}"),
            &s.with_token(),
            "",
        );
        assert_eq!(code, 403, "{file}");
    }
    let (code, summary) = s.http("GET", "/api/inspect?file=sub/walk.glb", &s.with_token(), "");
    assert_eq!(code, 200, "{summary}");
    assert!(summary.contains("\"clips\""), "{summary}");
    let recipe = "technique = \"spatial\"\nspacing_rel = 0.25\noutput = [\"x.stl\"]\n";
    let (code, opened) = s.http("POST", "/api/recipe", &s.with_token(), recipe);
    assert_eq!(code, 200, "{opened}");
    let opened: serde_json::Value = serde_json::from_str(&opened).expect("json");
    let want = serde_json::json!({"technique": "spatial", "spacing_rel": "0.25"});
    assert_eq!(opened["settings"], want, "the page's keys, not the files");
    let (code, _) = s.http("POST", "/api/recipe", &s.with_token(), "cuont = 3\n");
    assert_eq!(code, 422, "the library refuses an unknown key");
}

/// Polls `js` in the tab until it gives `want` (as text), for up to `secs`.
fn wait_for(tab: &headless_chrome::Tab, js: &str, want: &str, secs: u64) -> String {
    let start = Instant::now();
    loop {
        let got = tab
            .evaluate(js, false)
            .ok()
            .and_then(|r| r.value)
            .map(|v| v.as_str().map_or_else(|| v.to_string(), str::to_string))
            .unwrap_or_default();
        if got == want {
            return got;
        }
        assert!(
            start.elapsed().as_secs() < secs,
            "{js}: {got:?}, not {want:?}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn attr(tab: &headless_chrome::Tab, js: &str) -> String {
    let v = tab
        .evaluate(js, false)
        .ok()
        .and_then(|r| r.value)
        .unwrap_or_default();
    v.as_str().map_or_else(|| v.to_string(), str::to_string)
}

/// The share of the 3D view's pixels bright enough to be the (light)
/// sculpture rather than the dark background or the plate's grid.
const LIT_PIXELS: &str = "(() => { const c = document.querySelector('#view canvas'); \
    const t = document.createElement('canvas'); t.width = c.width; t.height = c.height; \
    const g = t.getContext('2d'); g.drawImage(c, 0, 0); \
    const d = g.getImageData(0, 0, t.width, t.height).data; let n = 0; \
    for (let i = 0; i < d.length; i += 4) if (d[i] > 150) n++; \
    return String(n / (d.length / 4)); })()";

/// Waits for the preview after a change and checks that the view's mesh
/// has the library's body count.
fn preview_shows_the_bodies(tab: &headless_chrome::Tab, change: &str) -> u64 {
    let job = attr(tab, "document.body.dataset.job");
    tab.evaluate(change, false).expect("change the settings");
    let fresh = format!(
        "(document.body.dataset.job !== '{job}' && document.getElementById('view').dataset.state) || 'waiting'"
    );
    wait_for(tab, &fresh, "done", 120);
    let components = attr(tab, "document.getElementById('view').dataset.components");
    let bodies = attr(tab, "document.getElementById('view').dataset.bodies");
    let triangles: u64 = attr(tab, "document.getElementById('view').dataset.triangles")
        .parse()
        .unwrap_or(0);
    assert!(triangles > 100, "a mesh is shown: {triangles} triangles");
    assert_eq!(components, bodies, "the view's bodies are the library's");
    let drawn: u64 = attr(tab, "document.getElementById('view').dataset.thin")
        .parse()
        .expect("the thin-wall overlay's count");
    let found: u64 = attr(tab, "document.getElementById('view').dataset.thinFound")
        .parse()
        .expect("the check's thin-wall count");
    assert!(
        drawn <= found.min(4096) && (drawn == 0) == (found == 0),
        "the overlay marks the check's thin walls: {drawn} drawn of {found}"
    );
    let grown: u64 = attr(tab, "document.getElementById('view').dataset.thickened")
        .parse()
        .expect("the thickening overlay's count");
    let changed: u64 = attr(
        tab,
        "document.getElementById('view').dataset.thickenedFound",
    )
    .parse()
    .expect("the vertices thickening changed");
    assert!(
        grown <= changed.min(4096) && (grown == 0) == (changed == 0),
        "the overlay marks what thickening changed: {grown} drawn of {changed}"
    );
    let lit: f64 = attr(tab, LIT_PIXELS).parse().unwrap_or(0.0);
    assert!(
        lit > 0.02,
        "the sculpture is drawn: {lit} of the view's pixels are lit"
    );
    bodies.parse().expect("a count")
}

#[test]
fn the_page_previews_and_exports_in_a_real_browser() {
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("out");
    let s = Studio::start(&[
        cesium().as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--preview-resolution".as_ref(),
        "50".as_ref(),
    ]);
    let Some(chromium) = chromium() else {
        if std::env::var(SKIP_BROWSER).is_ok_and(|v| v == "1") {
            eprintln!("skipped: no chromium and {SKIP_BROWSER}=1");
            return;
        }
        panic!(
            "the studio test needs headless Chromium: apt-get install chromium (it is on the README's apt line), point FUTURIST_CHROMIUM at a Chromium binary, or set {SKIP_BROWSER}=1 to skip this test"
        );
    };
    let options = browser_options(chromium);
    let browser =
        headless_chrome::Browser::new(options).expect("Chromium starts (apt install chromium)");
    let tab = browser.new_tab().expect("a tab");
    tab.navigate_to(&s.url()).expect("open the page");
    wait_for(
        &tab,
        "document.getElementById('view').dataset.state",
        "done",
        120,
    );
    let set = |pairs: &str| {
        format!(
            "for (const [k, v] of {pairs}) {{ const i = document.querySelector(`[name=${{k}}]`); i.value = v; i.dispatchEvent(new Event('change')); }}"
        )
    };
    let spatial = preview_shows_the_bodies(&tab, &set("[['technique', 'spatial']]"));
    assert!(spatial >= 1);
    tab.evaluate("document.getElementById('keep').click()", false)
        .expect("keep as A");
    let kept = "document.getElementById('view-a').dataset.components";
    wait_for(&tab, kept, &spatial.to_string(), 30);
    let temporal = set("[['technique', 'temporal'], ['count', '3'], ['resolution', '70']]");
    preview_shows_the_bodies(&tab, &temporal);
    assert_eq!(
        attr(&tab, "document.querySelector('[name=count]').value"),
        "3"
    );
    assert_eq!(
        attr(&tab, "document.getElementById('view').dataset.coloured"),
        "false"
    );
    // A beside it, with the three settings that differ.
    wait_for(
        &tab,
        "document.getElementById('diff').dataset.count",
        "3",
        10,
    );
    // The animation plays beside it, its three sample times marked.
    wait_for(
        &tab,
        "document.getElementById('marks').dataset.count",
        "3",
        30,
    );
    // Time as colour, when asked, in the view's vertex colours.
    preview_shows_the_bodies(&tab, &set("[['colour', 'time']]"));
    let coloured = "document.getElementById('view').dataset.coloured";
    assert_eq!(attr(&tab, coloured), "true");
    preview_shows_the_bodies(&tab, &set("[['colour', '']]"));
    // Walls thinner than a raised min_wall: the preview thickens them, as
    // the export does, and marks where thickening changed the solid; with
    // keep_thin it marks the thin walls instead; with walls thicker than
    // min_wall (0.5 mm here) thickening changes nothing.
    let count = |key: &str| -> u64 {
        attr(
            &tab,
            &format!("document.getElementById('view').dataset.{key}"),
        )
        .parse()
        .expect("an overlay's count")
    };
    preview_shows_the_bodies(&tab, &set("[['min_wall', '3']]"));
    assert!(count("thickened") > 0, "thickening under 3 mm is marked");
    let keep_thin = |on: bool| {
        format!(
            "{{ const i = document.querySelector('[name=keep_thin]'); i.checked = {on}; i.dispatchEvent(new Event('change')); }}"
        )
    };
    preview_shows_the_bodies(&tab, &keep_thin(true));
    assert!(count("thin") > 0, "walls under 3 mm kept thin are marked");
    assert_eq!(count("thickened"), 0, "nothing thickened");
    preview_shows_the_bodies(&tab, &keep_thin(false));
    preview_shows_the_bodies(&tab, &set("[['min_wall', '0.5']]"));
    assert_eq!(count("thin"), 0, "no wall under 0.5 mm");
    assert_eq!(
        count("thickened"),
        0,
        "thick walls: thickening changed nothing"
    );
    preview_shows_the_bodies(&tab, &set("[['min_wall', '']]"));
    // A [sweep] of the copy count as a contact grid, each cell's view
    // showing its library's body count.
    tab.evaluate(
        "document.getElementById('sweep-key-1').value = 'count'; document.getElementById('sweep-values-1').value = '2, 4'; document.getElementById('sweep').click()",
        false,
    )
    .expect("sweep");
    wait_for(
        &tab,
        "document.getElementById('grid').dataset.state",
        "done",
        120,
    );
    assert_eq!(
        attr(&tab, "document.getElementById('grid').dataset.cells"),
        "2"
    );
    assert_eq!(
        attr(&tab, "document.getElementById('grid').dataset.agree"),
        "2"
    );
    tab.evaluate(
        "document.getElementById('export-name').value = 'walk'; document.getElementById('export').click()",
        false,
    )
    .expect("export");
    wait_for(&tab, "document.body.dataset.exportState", "done", 300);
    let files = attr(&tab, "document.body.dataset.exportFiles");
    assert_eq!(files, "walk.stl,walk.json,walk.toml");
    let again = tmp.path().join("again.stl");
    let status = Command::new(BIN)
        .args(["sculpt", "--quiet", "--recipe"])
        .arg(out.join("walk.toml"))
        .arg("-o")
        .arg(&again)
        .status()
        .expect("sculpt --recipe");
    assert!(status.success());
    let exported = std::fs::read(out.join("walk.stl")).expect("exported STL");
    assert_eq!(
        std::fs::read(&again).expect("again"),
        exported,
        "the same STL bytes"
    );
    let saved = out.join("cli.toml");
    let cli = Command::new(BIN)
        .args([
            "sculpt",
            "--quiet",
            "--technique",
            "temporal",
            "--count",
            "3",
            "--resolution",
            "70",
        ])
        .arg(cesium())
        .arg("-o")
        .arg(out.join("walk.stl"))
        .arg("--report")
        .arg(out.join("walk.json"))
        .arg("--save-recipe")
        .arg(&saved)
        .status()
        .expect("sculpt --save-recipe");
    assert!(cli.success());
    let text = |p: &Path| std::fs::read_to_string(p).expect("recipe");
    assert_eq!(
        text(&out.join("walk.toml")),
        text(&saved),
        "--save-recipe's bytes"
    );
    assert_eq!(std::fs::read(out.join("walk.stl")).expect("stl"), exported);
}

/// The JSON chunk of a GLB.
fn glb_json(glb: &[u8]) -> serde_json::Value {
    assert_eq!(&glb[..4], b"glTF", "a GLB");
    let len = u32::from_le_bytes(glb[12..16].try_into().expect("4 bytes")) as usize;
    serde_json::from_slice(&glb[20..20 + len]).expect("the GLB's JSON")
}

/// A header's value in a response's head.
fn header<'a>(head: &'a str, name: &str) -> Option<&'a str> {
    head.lines().find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.eq_ignore_ascii_case(name).then(|| v.trim())
    })
}

/// The highest point (m, +Y up) of `scene` posed at `t` in its first clip:
/// every part's surface vertices.
fn top_at(scene: &futurist::scene::Scene, t: f32) -> f32 {
    let pose = scene.pose(Some(0), t);
    let mut top = f32::MIN;
    for (k, part) in scene.parts.iter().enumerate() {
        let n = scene.meshes[part.mesh].positions.len();
        let posed = scene.posed_points(k, &pose);
        top = posed[..n].iter().fold(top, |a, v| a.max(v.y));
    }
    top
}

/// A folder with CesiumMan as glTF, FBX and BVH.
fn three_walks(tmp: &Path) -> PathBuf {
    let root = tmp.join("walks");
    std::fs::create_dir_all(&root).expect("dir");
    for ext in ["glb", "fbx", "bvh"] {
        let from = cesium().with_extension(ext);
        std::fs::copy(&from, root.join(format!("CesiumMan.{ext}"))).expect("copy");
    }
    // A mesh sequence: a folder of numbered OBJ frames.
    let wave = root.join("wave");
    std::fs::create_dir_all(&wave).expect("dir");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/SequenceWave");
    for e in std::fs::read_dir(&data).expect("SequenceWave").flatten() {
        if e.path().extension().is_some_and(|x| x == "obj") {
            std::fs::copy(e.path(), wave.join(e.file_name())).expect("copy");
        }
    }
    root
}

/// FBX and BVH inputs are played as the library poses them: a GLB of
/// frames (one node each) with their times, the clip's start to its end;
/// each frame's highest point is the library's pose at its time, and the
/// FBX walk's the glTF original's. A .glb is sent as it is.
#[test]
fn every_input_is_played() {
    let tmp = tempfile::tempdir().expect("tmp");
    let root = three_walks(tmp.path());
    let out = tmp.path().join("out");
    let s = Studio::start(&[
        root.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--preview-resolution".as_ref(),
        "40".as_ref(),
    ]);
    let options = futurist::sculpt::recipe::Recipe::default()
        .read_options()
        .expect("options");
    let original = futurist::scene::open(&cesium(), &options).expect("the glTF");
    for ext in ["bvh", "fbx"] {
        let file = format!("CesiumMan.{ext}");
        let (code, head, glb) = s.raw(
            "GET",
            &format!("/api/animation?file={file}"),
            &s.with_token(),
            "",
        );
        assert_eq!(code, 200, "{file}: {}", String::from_utf8_lossy(&glb));
        let times: Vec<f32> = header(&head, "x-futurist-times")
            .expect("the frames' times")
            .split(',')
            .map(|t| t.parse().expect("a time"))
            .collect();
        let scene = futurist::scene::open(&root.join(&file), &options).expect("reads");
        let clip = &scene.clips[0];
        assert!(times.len() > 10, "{file}: {} frames", times.len());
        assert!(
            (times[0] - clip.start).abs() < 1e-4
                && (times[times.len() - 1] - clip.end).abs() < 1e-4
        );
        let json = glb_json(&glb);
        let meshes = json["meshes"].as_array().expect("meshes");
        assert_eq!(meshes.len(), times.len(), "{file}: a mesh per frame");
        for (k, &t) in times.iter().enumerate().step_by(7) {
            let position = meshes[k]["primitives"][0]["attributes"]["POSITION"]
                .as_u64()
                .expect("POSITION") as usize;
            let top = json["accessors"][position]["max"][1]
                .as_f64()
                .expect("bounds") as f32;
            assert!(
                (top - top_at(&scene, t)).abs() < 1e-3,
                "{file} at {t}: the library's pose"
            );
            if ext == "fbx" {
                let gltf = top_at(&original, t);
                assert!(
                    (top - gltf).abs() < 0.01,
                    "{file} at {t}: {top} m against the glTF's {gltf} m"
                );
            }
        }
    }
    let (code, head, glb) = s.raw(
        "GET",
        "/api/animation?file=CesiumMan.glb",
        &s.with_token(),
        "",
    );
    assert_eq!(code, 200);
    assert!(
        header(&head, "x-futurist-times").is_none(),
        "a .glb is played as it is"
    );
    assert_eq!(glb, std::fs::read(cesium()).expect("CesiumMan"));
    // The sequence folder is offered as `wave/` and played frame by frame.
    let (code, list) = s.http("GET", "/api/studio", &s.with_token(), "");
    assert_eq!(code, 200);
    assert!(list.contains("\"wave/\""), "{list}");
    let (code, head, glb) = s.raw("GET", "/api/animation?file=wave/", &s.with_token(), "");
    assert_eq!(code, 200, "{}", String::from_utf8_lossy(&glb));
    let frames = header(&head, "x-futurist-times")
        .expect("times")
        .split(',')
        .count();
    let json = glb_json(&glb);
    assert!(frames > 10, "{frames} frames of the wave");
    assert_eq!(json["meshes"].as_array().expect("meshes").len(), frames);
    let (code, summary) = s.http("GET", "/api/inspect?file=wave/", &s.with_token(), "");
    assert_eq!(code, 200, "{summary}");
    assert!(
        summary.contains("wave_####.obj"),
        "the sequence read: {summary}"
    );
    let (code, _) = s.http(
        "GET",
        "/api/animation?file=CesiumMan.bvh&clip=9",
        &s.with_token(),
        "",
    );
    assert_eq!(code, 422, "no clip 9");
    assert_eq!(
        s.http("GET", "/api/animation?file=../x.bvh", &s.with_token(), "")
            .0,
        403
    );
    let Some(chromium) = chromium() else {
        if std::env::var(SKIP_BROWSER).is_ok_and(|v| v == "1") {
            eprintln!("skipped the browser: no chromium and {SKIP_BROWSER}=1");
            return;
        }
        panic!(
            "the studio test needs headless Chromium (see the_page_previews_and_exports_in_a_real_browser)"
        );
    };
    played_in_the_browser(&s, chromium);
}

/// The page's player shows the BVH's and then the FBX's frames, the
/// preview's sample times marked on its timeline.
fn played_in_the_browser(s: &Studio, chromium: PathBuf) {
    let options = browser_options(chromium);
    let browser = headless_chrome::Browser::new(options).expect("Chromium starts");
    let tab = browser.new_tab().expect("a tab");
    tab.navigate_to(&s.url()).expect("open the page");
    let frames = "(+document.getElementById('anim').dataset.frames > 10) ? 'frames' : 'waiting'";
    wait_for(
        &tab,
        "document.getElementById('file').value",
        "CesiumMan.bvh",
        30,
    );
    wait_for(&tab, frames, "frames", 120);
    wait_for(
        &tab,
        "document.getElementById('view').dataset.state",
        "done",
        120,
    );
    let marks = "(+document.getElementById('marks').dataset.count > 0) ? 'marked' : 'waiting'";
    wait_for(&tab, marks, "marked", 30);
    tab.evaluate(
        "document.getElementById('anim').dataset.frames = '0'; const f = document.getElementById('file'); f.value = 'CesiumMan.fbx'; f.dispatchEvent(new Event('change'))",
        false,
    )
    .expect("open the FBX");
    wait_for(&tab, frames, "frames", 120);
}

#[test]
fn ctrl_c_stops_it_with_130() {
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("out");
    let mut s = Studio::start(&[cesium().as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert_eq!(s.http("GET", "/api/jobs", &s.with_token(), "").0, 200);
    let pid = libc::pid_t::try_from(s.child.id()).expect("a pid");
    // SAFETY: signalling the child this test started, by its id.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let start = Instant::now();
    let status = loop {
        if let Some(status) = s.child.try_wait().expect("wait") {
            break status;
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "still running after Ctrl-C"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(130));
    assert_eq!(files_under(&out), Vec::<PathBuf>::new());
}

/// The picture of the page in docs/studio.png (for the README):
/// `cargo test --release --test studio screenshot -- --ignored`, on a
/// quiet machine.
#[test]
#[ignore = "writes docs/studio.png; run by hand"]
fn screenshot() {
    use headless_chrome::protocol::cdp::Page::CaptureScreenshotFormatOption;
    let tmp = tempfile::tempdir().expect("tmp");
    let out = tmp.path().join("out");
    let s = Studio::start(&[cesium().as_os_str(), "--out".as_ref(), out.as_os_str()]);
    let options = headless_chrome::LaunchOptions {
        window_size: Some((1400, 860)),
        ..browser_options(chromium().expect("chromium"))
    };
    let browser = headless_chrome::Browser::new(options).expect("Chromium starts");
    let tab = browser.new_tab().expect("a tab");
    tab.navigate_to(&s.url()).expect("open the page");
    wait_for(
        &tab,
        "document.getElementById('view').dataset.state",
        "done",
        120,
    );
    wait_for(
        &tab,
        "document.getElementById('marks').dataset.count",
        "8",
        30,
    );
    let png = tab
        .capture_screenshot(CaptureScreenshotFormatOption::Png, None, None, true)
        .expect("a screenshot");
    std::fs::write(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/studio.png"),
        png,
    )
    .expect("write");
}

/// Headless Chromium with software GL, as every browser test launches it.
fn browser_options(chromium: PathBuf) -> headless_chrome::LaunchOptions<'static> {
    headless_chrome::LaunchOptions {
        path: Some(chromium),
        headless: true,
        sandbox: false,
        window_size: Some((1100, 700)),
        idle_browser_timeout: Duration::from_secs(300),
        args: vec![
            "--use-gl=swiftshader".as_ref(),
            "--enable-unsafe-swiftshader".as_ref(),
        ],
        ..Default::default()
    }
}
