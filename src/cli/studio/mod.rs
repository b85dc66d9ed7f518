//! `futurist studio`: a local web page to choose a sculpture by looking at
//! it. The binary serves the page (embedded: nothing is fetched at run
//! time) and an API over the library (`api`); the page's settings form is
//! generated from the library's schema.
//!
//! Guarantees: it listens on 127.0.0.1 only and prints its address with a
//! random per-run token on stdout (`--port 0` picks a free port); every
//! request is checked by `security` (token, `Host`, `Origin`) and bodies
//! are bounded ([`MAX_BODY`]); it reads only the named file or the
//! animations under the named folder and writes only under `--out`,
//! through the writers `sculpt` uses (atomic); at most two jobs run at once
//! and one preview per page (`jobs`). Ctrl-C (or SIGTERM) stops it as it
//! stops every command: jobs cancelled, temporary files removed, exit 130.
//!
//! Limits: no TLS and no accounts: it is for the machine it runs on (or a
//! `ssh -L` tunnel to it); anyone who has the printed address can use it.

mod api;
mod assets;
mod frames;
mod jobs;
mod preview;
mod recipes;
mod security;

use std::io::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use axum::extract::{Request, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};

/// Most bytes of a request body (settings, a recipe file).
pub const MAX_BODY: usize = 64 * 1024;

/// `futurist studio`'s arguments.
#[derive(clap::Args)]
pub struct StudioArgs {
    /// An animation to open, or a folder whose animations (.glb, .gltf, .fbx, .bvh) the page offers [default: the working directory].
    input: Option<PathBuf>,
    /// The port on 127.0.0.1 (0: any free port; the printed address says which).
    #[arg(long, default_value_t = 8765)]
    port: u16,
    /// Where exports are written (created if missing); nothing is written elsewhere.
    #[arg(long, value_name = "DIR", default_value = "futurist-studio")]
    out: PathBuf,
    /// Open the page in the desktop's browser (xdg-open).
    #[arg(long)]
    open: bool,
    /// The most narrow-band voxels a page may ask for [default: the library's max_voxels].
    #[arg(long, value_name = "N")]
    max_voxels: Option<u64>,
    /// The most copies a page may ask for [default: each technique's max_copies].
    #[arg(long, value_name = "N")]
    max_copies: Option<usize>,
    /// Voxels along the longest side of a preview (finer settings are previewed at this).
    #[arg(long, value_name = "N", default_value_t = 100, value_parser = clap::value_parser!(u32).range(8..=1000))]
    preview_resolution: u32,
}

/// What every handler shares.
pub struct App {
    port: u16,
    token: String,
    files: security::Files,
    out: PathBuf,
    caps: recipes::Caps,
    preview_resolution: u32,
    jobs: jobs::Jobs,
}

/// Runs the studio until Ctrl-C.
pub fn run(args: &StudioArgs, quiet: bool) -> Result<i32> {
    let files = security::Files::new(args.input.as_deref())?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let out = args.out.canonicalize()?;
    let listener = std::net::TcpListener::bind(("127.0.0.1", args.port))
        .with_context(|| format!("listening on 127.0.0.1:{}", args.port))?;
    listener.set_nonblocking(true)?;
    let port = listener.local_addr()?.port();
    let app = Arc::new(App {
        port,
        token: security::new_token()?,
        files,
        out,
        caps: recipes::Caps {
            max_voxels: args.max_voxels,
            max_copies: args.max_copies,
        },
        preview_resolution: args.preview_resolution,
        jobs: jobs::Jobs::default(),
    });
    let url = format!("http://127.0.0.1:{port}/?token={}", app.token);
    println!("{url}");
    std::io::stdout().flush()?;
    if !quiet {
        eprintln!(
            "futurist: studio on {url} (exports into {}); Ctrl-C stops it",
            app.out.display()
        );
    }
    if args.open {
        let _ = std::process::Command::new("xdg-open").arg(&url).spawn();
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::from_std(listener)?;
        axum::serve(listener, router(app)).await
    })?;
    Ok(0)
}

fn router(app: Arc<App>) -> axum::Router {
    axum::Router::new()
        .route("/", get(page))
        .route("/assets/{*path}", get(asset))
        .route("/api/schema", get(api::schema))
        .route("/api/studio", get(api::studio))
        .route("/api/inspect", get(api::inspect))
        .route("/api/animation", get(api::animation))
        .route("/api/validate", post(api::validate))
        .route("/api/recipe", post(api::open_recipe))
        .route("/api/preview", post(api::preview))
        .route("/api/glb", get(api::glb))
        .route("/api/progress", get(api::progress))
        .route("/api/jobs", get(api::jobs))
        .route("/api/export", post(api::export))
        .route("/api/sweep", post(api::sweep))
        .route("/api/cell", get(api::cell))
        .layer(axum::extract::DefaultBodyLimit::max(MAX_BODY))
        .layer(axum::middleware::from_fn_with_state(app.clone(), guard))
        .with_state(app)
}

/// Refuses a request without the token, from another host name or from
/// another site's page, before any handler runs; adds the headers that
/// keep the page out of other sites' frames.
async fn guard(State(app): State<Arc<App>>, req: Request, next: Next) -> Response {
    let h = req.headers();
    let text = |name: header::HeaderName| h.get(name).and_then(|v| v.to_str().ok());
    let query_token = req
        .uri()
        .query()
        .and_then(|q| q.split('&').find_map(|kv| kv.strip_prefix("token=")));
    let cookie_name = security::cookie_name(app.port);
    let cookie = text(header::COOKIE).and_then(|c| security::cookie_value(c, &cookie_name));
    let given: Vec<&str> = [
        query_token,
        text(header::HeaderName::from_static("x-futurist-token")),
        cookie,
    ]
    .into_iter()
    .flatten()
    .collect();
    if let Some((status, why)) = security::refuse(
        app.port,
        &app.token,
        text(header::HOST),
        text(header::ORIGIN),
        &given,
    ) {
        let status = StatusCode::from_u16(status).unwrap_or(StatusCode::FORBIDDEN);
        return (status, why).into_response();
    }
    let mut response = next.run(req).await;
    let headers = response.headers_mut();
    for (name, value) in [
        (header::X_FRAME_OPTIONS, "DENY"),
        (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        (header::CACHE_CONTROL, "no-store"),
        (header::CONTENT_SECURITY_POLICY, "frame-ancestors 'none'"),
    ] {
        headers.insert(name, HeaderValue::from_static(value));
    }
    response
}

/// `GET /?token=`: the page, and the cookie that carries the token for its
/// module imports.
async fn page(State(app): State<Arc<App>>) -> Response {
    let cookie = format!(
        "{}={}; Path=/; HttpOnly; SameSite=Strict",
        security::cookie_name(app.port),
        app.token
    );
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8".to_string()),
            (header::SET_COOKIE, cookie),
        ],
        assets::INDEX,
    )
        .into_response()
}

/// `GET /assets/PATH`: the page's scripts, styles and three.js.
async fn asset(axum::extract::Path(path): axum::extract::Path<String>) -> Response {
    match assets::find(&path) {
        Some((kind, body)) => ([(header::CONTENT_TYPE, kind)], body).into_response(),
        None => (StatusCode::NOT_FOUND, "no such asset").into_response(),
    }
}
