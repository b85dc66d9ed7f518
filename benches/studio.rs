//! The studio's preview latency: from the page's request to the GLB it
//! shows, CesiumMan x 8 (temporal) at the studio's preview resolution
//! (100 voxels along the longest side), over HTTP to a running
//! `futurist studio`, as the page asks (`POST /api/preview`, then
//! `GET /api/glb`). Prints the preview's body count, its check's time, what
//! thickening changed and what it left out once.
//!
//! Run: `cargo bench --bench studio`.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};

use criterion::{Criterion, criterion_group, criterion_main};

/// One request to the studio on `port`; returns the body.
fn http(port: u16, token: &str, method: &str, path: &str, body: &str) -> Vec<u8> {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let head = format!(
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\
         x-futurist-token: {token}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    s.write_all(head.as_bytes()).unwrap();
    s.write_all(body.as_bytes()).unwrap();
    let mut out = Vec::new();
    s.read_to_end(&mut out).unwrap();
    assert!(
        out.starts_with(b"HTTP/1.1 200"),
        "{}",
        String::from_utf8_lossy(&out[..out.len().min(300)])
    );
    let at = out.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
    out.split_off(at)
}

fn bench(c: &mut Criterion) {
    let input = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/CesiumMan/CesiumMan.glb"
    );
    let out = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_futurist"))
        .args(["studio", input, "--port", "0", "--quiet", "--out"])
        .arg(out.path())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let rest = line.trim().strip_prefix("http://127.0.0.1:").unwrap();
    let (port, token) = rest.split_once("/?token=").unwrap();
    let port: u16 = port.parse().unwrap();
    let ask = r#"{"client": "bench", "settings": {"technique": "temporal", "count": "8"}}"#;
    let preview = || {
        let reply: serde_json::Value =
            serde_json::from_slice(&http(port, token, "POST", "/api/preview", ask)).unwrap();
        let glb = http(port, token, "GET", reply["glb"].as_str().unwrap(), "");
        (reply, glb.len())
    };
    let (reply, bytes) = preview();
    eprintln!(
        "CesiumMan x 8 preview: {} bodies, {bytes} bytes of GLB, {} s of print check, {} vertices thickened; left out: {}",
        reply["report"]["bodies"],
        reply["report"]["timings"]["check"],
        reply["report"]["thickened"]["found"],
        reply["skipped"]
    );
    let mut g = c.benchmark_group("studio_preview");
    g.sample_size(10);
    g.bench_function("cesium_x8_request_to_glb", |b| b.iter(preview));
    g.finish();
    let _ = child.kill();
    let _ = child.wait();
}

criterion_group!(benches, bench);
criterion_main!(benches);
