//! The studio's API: the settings schema, the files and their summaries,
//! validation, previews (GLB), progress (Server-Sent Events) and exports.
//! Each calls the library as `futurist sculpt` does: [`Recipe`], the
//! pipeline with a [`Progress`], the writers.

use std::convert::Infallible;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use axum::Json;
use axum::extract::{Query, State};
use axum::http::{StatusCode, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futurist::colour::palette::Palette;
use futurist::mesh::formats::MeshFormat;
use futurist::sculpt::recipe::Recipe;
use serde::Deserialize;

use super::App;
use super::jobs::{Kind, Refused, Slot, valid_client};
use super::recipes::{Bad, FieldError, preview_recipe, recipe_of};

/// A page's request for a preview, a validation or an export.
#[derive(Deserialize)]
pub struct Ask {
    /// The page's id (one preview at a time per id).
    #[serde(default)]
    client: String,
    /// The file, as `/api/files` names it (`""`: the first).
    #[serde(default)]
    file: String,
    /// Recipe keys and their values as the form holds them.
    #[serde(default)]
    settings: serde_json::Map<String, serde_json::Value>,
    /// An export's file stem.
    #[serde(default)]
    name: String,
    /// An export's formats (extensions).
    #[serde(default)]
    formats: Vec<String>,
    /// A sweep: one or two recipe keys, each with the values to try.
    #[serde(default)]
    sweep: serde_json::Map<String, serde_json::Value>,
}

/// A `?client=` (and `&job=`) query.
#[derive(Deserialize)]
pub struct Which {
    #[serde(default)]
    client: String,
    #[serde(default)]
    job: u64,
    #[serde(default)]
    file: String,
    #[serde(default)]
    cell: usize,
    /// A clip's index (`/api/animation`).
    #[serde(default)]
    clip: Option<usize>,
}

fn error(status: StatusCode, message: impl Into<String>) -> Response {
    (status, Json(serde_json::json!({"error": message.into()}))).into_response()
}

fn bad(b: Bad) -> Response {
    match b {
        Bad::File(m) => error(StatusCode::FORBIDDEN, m),
        Bad::Settings(errors) => (
            StatusCode::UNPROCESSABLE_ENTITY,
            Json(serde_json::json!({"error": "settings refused", "errors": errors})),
        )
            .into_response(),
    }
}

fn refused(r: Refused) -> Response {
    match r {
        Refused::Superseded => error(StatusCode::CONFLICT, "superseded by a newer request"),
        Refused::Busy(why) => error(StatusCode::SERVICE_UNAVAILABLE, why),
        Refused::Failed(e) => (
            StatusCode::UNPROCESSABLE_ENTITY,
            Json(serde_json::json!({
                "error": super::super::one_line(&super::super::message(&e)),
                "errors": [FieldError { key: String::new(), message: e.to_string() }],
            })),
        )
            .into_response(),
    }
}

/// `GET /api/schema`: the library's settings schema, as `futurist settings --json`.
pub async fn schema() -> Json<serde_json::Value> {
    Json(futurist::sculpt::schema::to_json())
}

/// `GET /api/studio`: the files offered, the caps, the preview's detail,
/// the export formats.
pub async fn studio(State(app): State<Arc<App>>) -> Json<serde_json::Value> {
    Json(serde_json::json!({
        "files": app.files.list(),
        "max_voxels": app.caps.max_voxels,
        "max_copies": app.caps.max_copies,
        "preview_resolution": app.preview_resolution,
        "formats": EXPORT_FORMATS,
        "out": app.out.display().to_string(),
    }))
}

/// What an export may write.
const EXPORT_FORMATS: [&str; 6] = ["stl", "3mf", "obj", "ply", "glb", "vdb"];

/// `GET /api/inspect?file=`: what `futurist inspect --json` says of it.
pub async fn inspect(State(app): State<Arc<App>>, Query(q): Query<Which>) -> Response {
    let path = match app.files.resolve(&q.file) {
        Ok(p) => p,
        Err(e) => return error(StatusCode::FORBIDDEN, e.to_string()),
    };
    let summary = tokio::task::spawn_blocking(move || {
        let options = Recipe::default().read_options()?;
        super::super::inspect::summary(&path, &options)
    })
    .await;
    match summary {
        Ok(Ok(v)) => Json(v).into_response(),
        Ok(Err(e)) => error(StatusCode::UNPROCESSABLE_ENTITY, e.to_string()),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

/// Most bytes of an animation the page plays.
const MAX_PLAYED: u64 = 64 << 20;

/// `GET /api/animation?file=&clip=`: what the page plays. A `.glb` input is
/// sent as it is (three.js plays its clips); any other input (FBX, BVH, a
/// mesh sequence, a `.gltf` with files beside it) as the library reads and
/// poses it: clip `clip` (default the first) as posed frames, one GLB node
/// each, their times in the `x-futurist-times` header (see [`super::frames`]).
pub async fn animation(State(app): State<Arc<App>>, Query(q): Query<Which>) -> Response {
    let path = match app.files.resolve(&q.file) {
        Ok(p) => p,
        Err(e) => return error(StatusCode::FORBIDDEN, e.to_string()),
    };
    let glb = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if !glb {
        return posed_frames(path, q.clip).await;
    }
    let size = std::fs::metadata(&path)
        .map(|m| m.len())
        .unwrap_or(u64::MAX);
    if size > MAX_PLAYED {
        return error(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!("the page plays files of at most {} MB", MAX_PLAYED >> 20),
        );
    }
    match tokio::task::spawn_blocking(move || std::fs::read(&path)).await {
        Ok(Ok(bytes)) => ([(header::CONTENT_TYPE, "model/gltf-binary")], bytes).into_response(),
        Ok(Err(e)) => error(StatusCode::NOT_FOUND, e.to_string()),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

/// The posed frames of `path`'s clip `clip` (its first when it has clips
/// and `clip` is `None`), as a GLB with the frames' times in a header.
async fn posed_frames(path: PathBuf, clip: Option<usize>) -> Response {
    let made = tokio::task::spawn_blocking(move || {
        let options = Recipe::default().read_options()?;
        let scene = futurist::scene::open(&path, &options)?;
        let clip = clip.or((!scene.clips.is_empty()).then_some(0));
        super::frames::frames(&scene, clip)
    })
    .await;
    match made {
        Ok(Ok(f)) => {
            let times: Vec<String> = f.times.iter().map(|t| format!("{t:.4}")).collect();
            (
                [
                    (header::CONTENT_TYPE, "model/gltf-binary".to_string()),
                    (
                        header::HeaderName::from_static("x-futurist-times"),
                        times.join(","),
                    ),
                ],
                f.glb,
            )
                .into_response()
        }
        Ok(Err(e)) => error(
            StatusCode::UNPROCESSABLE_ENTITY,
            super::super::one_line(&super::super::message(&e)),
        ),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

/// `POST /api/validate`: `{ok}` or the library's message per refused setting.
pub async fn validate(State(app): State<Arc<App>>, Json(ask): Json<Ask>) -> Response {
    match recipe_of(&app.files, &ask.file, &ask.settings, app.caps) {
        Ok(_) => Json(serde_json::json!({"ok": true, "errors": []})).into_response(),
        Err(b) => bad(b),
    }
}

/// `POST /api/recipe` (a recipe file's TOML): its settings as the page's
/// form holds them.
pub async fn open_recipe(body: String) -> Response {
    let read = Recipe::from_toml(&body, std::path::Path::new(""));
    let r = match read {
        Ok(r) => r,
        Err(e) => {
            return bad(Bad::Settings(vec![FieldError {
                key: String::new(),
                message: e.to_string(),
            }]));
        }
    };
    let table = toml::Table::try_from(&r).unwrap_or_default();
    let mut settings = serde_json::Map::new();
    for (key, value) in table {
        let page = futurist::sculpt::schema::find(&key).is_some_and(|s| {
            !matches!(
                s.group,
                futurist::sculpt::schema::Group::Files | futurist::sculpt::schema::Group::Placement
            )
        });
        let v = match value {
            toml::Value::Boolean(b) => serde_json::Value::Bool(b),
            toml::Value::String(s) => serde_json::Value::String(s),
            other => serde_json::Value::String(other.to_string()),
        };
        if page {
            settings.insert(key, v);
        }
    }
    Json(serde_json::json!({"settings": settings})).into_response()
}

/// What the page shows of a preview's report, with what thickening
/// changed.
fn summary(preview: &super::preview::Preview) -> serde_json::Value {
    let rep = &preview.sculpture.report;
    serde_json::json!({
        "bodies": rep.mesh.bodies,
        "triangles": rep.mesh.triangles,
        "printable": rep.mesh.failure().is_none() && rep.print.printable(),
        "verdict": super::super::describe(&rep.mesh),
        "problems": rep.print.problems,
        "warnings": rep.warnings,
        "times": rep.stamps.iter().map(|s| s.time).collect::<Vec<_>>(),
        "time_range": rep.time_range,
        "voxel_mm": rep.voxel_mm,
        "timings": rep.timings,
        "bbox_mm": [rep.mesh.bbox_min, rep.mesh.bbox_max],
        "thin": overlay(&rep.print.thin_points, rep.print.thinnest_wall),
        "thickened": overlay(&preview.thickened, rep.thickening.and_then(|t| t.thinnest_before)),
    })
}

/// The most points a preview sends for one overlay.
const OVERLAY_POINTS: usize = 4096;

/// An overlay's places (print mm): how many there are, at most
/// [`OVERLAY_POINTS`] of them, evenly taken, and the thinnest wall they
/// are about. The thin walls are where the check found walls thinner than
/// `min_wall` in the finished mesh; the thickened places are where
/// thickening changed the solid ([`super::preview`]).
fn overlay(all: &[[f32; 3]], thinnest: Option<f32>) -> serde_json::Value {
    let step = all.len().div_ceil(OVERLAY_POINTS).max(1);
    let points: Vec<[f32; 3]> = all.iter().step_by(step).copied().collect();
    serde_json::json!({
        "found": all.len(),
        "thinnest_mm": thinnest,
        "points_mm": points,
    })
}

/// The preview's GLB: the sculpture in its time colours or bands, if asked.
fn glb_of(s: &futurist::sculpt::Sculpture) -> futurist::Result<Vec<u8>> {
    let (mesh, colours) = s.preview()?;
    Ok(match colours {
        Some(c) => {
            let base = Palette::parse(&s.report.settings.palette)?.at(0.5);
            MeshFormat::Glb.coloured_bytes(&mesh, &c, base)?
        }
        None => MeshFormat::Glb.bytes(&mesh),
    })
}

/// The recipe of `file` with the page's `settings` at the preview's
/// detail, and what the preview leaves out; or the response refusing them.
fn preview_of(
    app: &App,
    file: &str,
    settings: &serde_json::Map<String, serde_json::Value>,
) -> Result<(futurist::sculpt::recipe::Recipe, Vec<String>), Response> {
    let r = recipe_of(&app.files, file, settings, app.caps).map_err(bad)?;
    preview_recipe(&r, app.preview_resolution).map_err(|e| {
        bad(Bad::Settings(vec![FieldError {
            key: String::new(),
            message: e.to_string(),
        }]))
    })
}

/// `POST /api/preview`: the sculpture at the preview's detail; its GLB is
/// then at `/api/glb?client=&job=`.
pub async fn preview(State(app): State<Arc<App>>, Json(ask): Json<Ask>) -> Response {
    if !valid_client(&ask.client) {
        return error(
            StatusCode::BAD_REQUEST,
            "client: 1 to 64 letters, digits or '-'",
        );
    }
    let (p, skipped) = match preview_of(&app, &ask.file, &ask.settings) {
        Ok(x) => x,
        Err(refused) => return refused,
    };
    let ran = app
        .jobs
        .run(&ask.client, Kind::Preview, move |progress| {
            let s = super::preview::sculpt(&p, progress)?;
            progress.begin("glb");
            Ok((glb_of(&s.sculpture)?, summary(&s)))
        })
        .await;
    let (job, (glb, report)) = match ran {
        Ok(x) => x,
        Err(r) => return refused(r),
    };
    if let Some(c) = app.jobs.find(&ask.client)
        && let Ok(mut g) = c.glb.lock()
    {
        *g = Some((job, Arc::new(glb)));
    }
    Json(serde_json::json!({
        "job": job,
        "glb": format!("/api/glb?client={}&job={job}", ask.client),
        "report": report,
        "skipped": skipped,
    }))
    .into_response()
}

/// A GLB kept for the page, or 404 with `missing`.
fn glb_or(found: Option<Arc<Vec<u8>>>, missing: &str) -> Response {
    match found {
        Some(bytes) => (
            [(header::CONTENT_TYPE, "model/gltf-binary")],
            bytes.as_ref().clone(),
        )
            .into_response(),
        None => error(StatusCode::NOT_FOUND, missing),
    }
}

/// `GET /api/glb?client=&job=`: the page's latest preview.
pub async fn glb(State(app): State<Arc<App>>, Query(q): Query<Which>) -> Response {
    let found = app.jobs.find(&q.client).and_then(|c| {
        let g = c.glb.lock().ok()?;
        g.as_ref()
            .filter(|(job, _)| *job == q.job)
            .map(|(_, b)| b.clone())
    });
    glb_or(found, "no such preview (a newer one replaced it?)")
}

fn slot_json(slot: &std::sync::Mutex<Slot>) -> serde_json::Value {
    let Ok(s) = slot.lock() else {
        return serde_json::Value::Null;
    };
    let snap = s.progress.as_ref().map(|p| p.snapshot());
    serde_json::json!({
        "job": s.job,
        "state": s.state,
        "stage": snap.as_ref().map(|x| x.stage),
        "index": snap.as_ref().map(|x| x.index),
        "fraction": snap.and_then(|x| x.fraction),
    })
}

/// `GET /api/progress?client=`: the page's preview and export, as events
/// every 150 ms.
pub async fn progress(
    State(app): State<Arc<App>>,
    Query(q): Query<Which>,
) -> Sse<impl futures_util::Stream<Item = Result<Event, Infallible>>> {
    let stream =
        futures_util::stream::unfold((app, q.client, true), |(app, id, first)| async move {
            if !first {
                tokio::time::sleep(Duration::from_millis(150)).await;
            }
            let v = match app.jobs.find(&id) {
                Some(c) => serde_json::json!({
                    "preview": slot_json(&c.preview),
                    "export": slot_json(&c.export),
                "sweep": slot_json(&c.sweep),
                }),
                None => serde_json::json!({"preview": null, "export": null}),
            };
            let event = Event::default().data(v.to_string());
            Some((Ok(event), (app, id, false)))
        });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

/// `GET /api/jobs`: jobs running now and the peaks seen.
pub async fn jobs(State(app): State<Arc<App>>) -> Json<serde_json::Value> {
    use std::sync::atomic::Ordering;
    Json(serde_json::json!({
        "running": app.jobs.running(),
        "peak_running": app.jobs.peak_running.load(Ordering::SeqCst),
        "peak_previews_per_page": app.jobs.peak_per_client.load(Ordering::SeqCst),
        "max_running": super::jobs::MAX_RUNNING,
    }))
}

/// `POST /api/export`: the full-resolution sculpture in each of `formats`,
/// its report and its recipe, into `--out`, as `futurist sculpt` writes them.
pub async fn export(State(app): State<Arc<App>>, Json(ask): Json<Ask>) -> Response {
    if !valid_client(&ask.client) {
        return error(
            StatusCode::BAD_REQUEST,
            "client: 1 to 64 letters, digits or '-'",
        );
    }
    let name = match super::security::export_name(&ask.name) {
        Ok(n) => n.to_string(),
        Err(e) => return error(StatusCode::BAD_REQUEST, e.to_string()),
    };
    if ask.formats.is_empty()
        || ask
            .formats
            .iter()
            .any(|f| !EXPORT_FORMATS.contains(&f.as_str()))
    {
        return error(
            StatusCode::BAD_REQUEST,
            format!("formats: some of {}", EXPORT_FORMATS.join(", ")),
        );
    }
    let mut r = match recipe_of(&app.files, &ask.file, &ask.settings, app.caps) {
        Ok(r) => r,
        Err(b) => return bad(b),
    };
    let out = app.out.clone();
    let at = |ext: &str| out.join(format!("{name}.{ext}"));
    r.output = ask.formats.iter().map(|f| at(f)).collect();
    r.report = Some(at("json"));
    let recipe_file = at("toml");
    let ran = app
        .jobs
        .run(&ask.client, Kind::Export, move |progress| {
            let meshes = super::super::sculpt_meshes(&r, true, Some(progress))?;
            super::super::recipe::save(&r, &recipe_file)?;
            Ok((written(&r, &recipe_file), meshes))
        })
        .await;
    match ran {
        Ok((job, (files, meshes))) => Json(serde_json::json!({
            "job": job,
            "files": files,
            "bodies": meshes.iter().map(|m| m.bodies).collect::<Vec<_>>(),
            "verdicts": meshes.iter().map(super::super::describe).collect::<Vec<_>>(),
        }))
        .into_response(),
        Err(e) => refused(e),
    }
}

/// The names of the files an export wrote, in its folder.
fn written(r: &Recipe, recipe_file: &std::path::Path) -> Vec<String> {
    let mut paths: Vec<PathBuf> = r.output.clone();
    paths.extend(r.report.clone());
    paths.push(recipe_file.to_path_buf());
    paths
        .iter()
        .filter(|p| p.is_file())
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect()
}

/// Most sculptures in a sweep's contact grid.
const MAX_CELLS: usize = 12;

/// The cells of a sweep: every combination of one or two keys' values
/// (the first key's values vary slowest), each as settings over `base`.
fn cells_of(
    base: &serde_json::Map<String, serde_json::Value>,
    sweep: &serde_json::Map<String, serde_json::Value>,
) -> Result<Vec<serde_json::Map<String, serde_json::Value>>, String> {
    if sweep.is_empty() || sweep.len() > 2 {
        return Err("a sweep varies one or two settings".into());
    }
    let mut cells = vec![base.clone()];
    for (key, values) in sweep {
        let Some(values) = values.as_array().filter(|v| !v.is_empty()) else {
            return Err(format!("sweep {key}: a list of values"));
        };
        cells = cells
            .iter()
            .flat_map(|c| {
                values.iter().map(move |v| {
                    let mut c = c.clone();
                    c.insert(key.clone(), v.clone());
                    c
                })
            })
            .collect();
        if cells.len() > MAX_CELLS {
            return Err(format!("a sweep makes at most {MAX_CELLS} sculptures"));
        }
    }
    Ok(cells)
}

/// `POST /api/sweep {client, file, settings, sweep}`: a contact grid of
/// previews, one per combination of the swept values, each checked by the
/// library; their GLBs are then at `/api/cell?client=&job=&cell=`.
pub async fn sweep(State(app): State<Arc<App>>, Json(ask): Json<Ask>) -> Response {
    if !valid_client(&ask.client) {
        return error(
            StatusCode::BAD_REQUEST,
            "client: 1 to 64 letters, digits or '-'",
        );
    }
    let cells = match cells_of(&ask.settings, &ask.sweep) {
        Ok(c) => c,
        Err(e) => return error(StatusCode::BAD_REQUEST, e),
    };
    let mut recipes = Vec::new();
    for c in &cells {
        match preview_of(&app, &ask.file, c) {
            Ok((p, _)) => recipes.push(p),
            Err(refused) => return refused,
        }
    }
    let ran = app
        .jobs
        .run(&ask.client, Kind::Sweep, move |progress| {
            let mut out = Vec::new();
            for p in &recipes {
                let s = super::preview::sculpt(p, progress)?;
                out.push((Arc::new(glb_of(&s.sculpture)?), summary(&s)));
            }
            Ok(out)
        })
        .await;
    let (job, made) = match ran {
        Ok(x) => x,
        Err(r) => return refused(r),
    };
    let reports: Vec<serde_json::Value> = made
        .iter()
        .zip(&cells)
        .enumerate()
        .map(|(k, ((_, report), settings))| {
            serde_json::json!({
                "settings": settings,
                "report": report,
                "glb": format!("/api/cell?client={}&job={job}&cell={k}", ask.client),
            })
        })
        .collect();
    if let Some(c) = app.jobs.find(&ask.client)
        && let Ok(mut g) = c.cells.lock()
    {
        *g = Some((job, made.into_iter().map(|(glb, _)| glb).collect()));
    }
    Json(serde_json::json!({"job": job, "cells": reports})).into_response()
}

/// `GET /api/cell?client=&job=&cell=`: one GLB of the page's latest sweep.
pub async fn cell(State(app): State<Arc<App>>, Query(q): Query<Which>) -> Response {
    let found = app.jobs.find(&q.client).and_then(|c| {
        let g = c.cells.lock().ok()?;
        let (job, glbs) = g.as_ref()?;
        (*job == q.job).then(|| glbs.get(q.cell).cloned()).flatten()
    });
    glb_or(found, "no such cell (a newer sweep replaced it?)")
}
