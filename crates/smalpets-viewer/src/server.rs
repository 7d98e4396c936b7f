//! `smalpets serve`: the viewer page, each avatar's payload and its downloads over HTTP
//! on loopback (another host only when asked).
//!
//! Everything it serves is in memory or made on request: the page is embedded, the
//! payloads are built at start, and the PLY, GLB and GIF downloads are written from
//! the loaded avatars; no request names a file, so none can reach outside. The state
//! is read-only after start, so clients cannot disturb each other; GIFs (the one costly
//! request) are rendered one at a time on the blocking pool.

use std::net::SocketAddr;
use std::sync::Arc;

use axum::Router;
use axum::extract::{Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use serde::Deserialize;
use smalpets_export::{Clip, rigged_glb};
use smalpets_pipeline::playback::{load_frames, plan_cameras, play};
use smalpets_pipeline::sink::Sink;
use smalpets_pipeline::stage::CameraMode;
use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::Driver;
use smalpets_rig::motion;
use smalpets_smal::BodyModel;
use tokio::sync::Semaphore;

/// One avatar the server shows.
pub struct Entry {
    pub name: String,
    pub avatar: Avatar,
    pub model: Arc<BodyModel>,
    /// Its payload ([`crate::payload::build`]).
    pub payload: Vec<u8>,
}

struct Shared {
    entries: Vec<Entry>,
    page: String,
    gif: Semaphore,
}

/// GIF sides the server renders (pixels).
const GIF_SIDES: std::ops::RangeInclusive<u32> = 64..=512;
/// Frame rate of the GIF downloads.
const GIF_FPS: f32 = 15.0;

/// The routes over `entries`.
pub fn router(entries: Vec<Entry>) -> Router {
    let shared = Arc::new(Shared {
        entries,
        page: crate::page::served(),
        gif: Semaphore::new(1),
    });
    Router::new()
        .route("/", get(page))
        .route("/index.html", get(page))
        .route("/api/avatars", get(list))
        .route("/api/avatars/{id}/payload", get(payload))
        .route("/api/avatars/{id}/avatar.ply", get(ply))
        .route("/api/avatars/{id}/avatar.glb", get(glb))
        .route("/api/avatars/{id}/motion.gif", get(gif))
        .fallback(|| async { (StatusCode::NOT_FOUND, "no such page\n") })
        .with_state(shared)
}

/// A running server.
pub struct Server {
    addr: SocketAddr,
    thread: std::thread::JoinHandle<std::io::Result<()>>,
}

impl Server {
    /// Binds `addr` (port 0: any free port) and serves `entries` on a thread of its own.
    pub fn start(entries: Vec<Entry>, addr: SocketAddr) -> anyhow::Result<Self> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_io()
            .enable_time()
            .build()?;
        let listener = runtime
            .block_on(tokio::net::TcpListener::bind(addr))
            .map_err(|e| anyhow::anyhow!("cannot listen on {addr}: {e}"))?;
        let addr = listener.local_addr()?;
        let app = router(entries);
        let thread =
            std::thread::spawn(move || runtime.block_on(axum::serve(listener, app).into_future()));
        Ok(Self { addr, thread })
    }

    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serves until the process ends (or the server fails).
    pub fn wait(self) -> anyhow::Result<()> {
        match self.thread.join() {
            Ok(r) => Ok(r?),
            Err(_) => anyhow::bail!("the server thread panicked"),
        }
    }
}

fn error(status: StatusCode, text: impl Into<String>) -> Response {
    let mut t = text.into();
    t.push('\n');
    (
        status,
        [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
        t,
    )
        .into_response()
}

fn entry(s: &Shared, id: &str) -> Result<usize, Response> {
    id.parse::<usize>()
        .ok()
        .filter(|&i| i < s.entries.len())
        .ok_or_else(|| error(StatusCode::NOT_FOUND, format!("no avatar `{id}`")))
}

fn file(bytes: Vec<u8>, kind: &'static str, name: String) -> Response {
    (
        [
            (header::CONTENT_TYPE, kind.to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{name}\""),
            ),
        ],
        bytes,
    )
        .into_response()
}

async fn page(State(s): State<Arc<Shared>>) -> Response {
    (
        [(header::CONTENT_TYPE, "text/html; charset=utf-8")],
        s.page.clone(),
    )
        .into_response()
}

async fn list(State(s): State<Arc<Shared>>) -> Response {
    let list: Vec<_> = s
        .entries
        .iter()
        .enumerate()
        .map(|(i, e)| {
            serde_json::json!({"id": i, "name": e.name, "gaussians": e.avatar.gaussians.len()})
        })
        .collect();
    (
        [(header::CONTENT_TYPE, "application/json")],
        serde_json::Value::Array(list).to_string(),
    )
        .into_response()
}

async fn payload(State(s): State<Arc<Shared>>, Path(id): Path<String>) -> Response {
    match entry(&s, &id) {
        Ok(i) => file(
            s.entries[i].payload.clone(),
            "application/octet-stream",
            format!("{}.spv", s.entries[i].name),
        ),
        Err(r) => r,
    }
}

async fn ply(State(s): State<Arc<Shared>>, Path(id): Path<String>) -> Response {
    let i = match entry(&s, &id) {
        Ok(i) => i,
        Err(r) => return r,
    };
    let mut bytes = Vec::new();
    match smalpets_splat::write_ply_to(&mut bytes, &s.entries[i].avatar.gaussians) {
        Ok(()) => file(
            bytes,
            "application/octet-stream",
            format!("{}.ply", s.entries[i].name),
        ),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MotionQuery {
    motion: Option<String>,
    size: Option<u32>,
}

/// A library motion by name (no files: a request cannot name one).
fn library_motion(name: &str) -> Result<motion::Motion, Response> {
    motion::named(name).ok_or_else(|| {
        let names: Vec<&str> = motion::LIBRARY.iter().map(|(n, _)| *n).collect();
        error(
            StatusCode::BAD_REQUEST,
            format!("unknown motion `{name}` (known: {})", names.join(", ")),
        )
    })
}

async fn glb(
    State(s): State<Arc<Shared>>,
    Path(id): Path<String>,
    Query(q): Query<MotionQuery>,
) -> Response {
    let i = match entry(&s, &id) {
        Ok(i) => i,
        Err(r) => return r,
    };
    let e = &s.entries[i];
    let mut clips = Vec::new();
    if let Some(name) = &q.motion {
        let m = match library_motion(name) {
            Ok(m) => m,
            Err(r) => return r,
        };
        match m.frames_on(&e.model, &e.avatar, 24.0, None) {
            Ok(frames) => clips.push(Clip {
                name: m.name().to_string(),
                fps: 24.0,
                frames,
            }),
            Err(err) => return error(StatusCode::INTERNAL_SERVER_ERROR, err.to_string()),
        }
    }
    match rigged_glb(&e.model, &e.avatar, &clips) {
        Ok(bytes) => file(bytes, "model/gltf-binary", format!("{}.glb", e.name)),
        Err(err) => error(StatusCode::INTERNAL_SERVER_ERROR, err.to_string()),
    }
}

async fn gif(
    State(s): State<Arc<Shared>>,
    Path(id): Path<String>,
    Query(q): Query<MotionQuery>,
) -> Response {
    let i = match entry(&s, &id) {
        Ok(i) => i,
        Err(r) => return r,
    };
    let size = q.size.unwrap_or(256);
    if !GIF_SIDES.contains(&size) {
        return error(
            StatusCode::BAD_REQUEST,
            format!("size {size} is out of range (64 to 512 pixels)"),
        );
    }
    let name = q.motion.unwrap_or_else(|| "walk".into());
    if let Err(r) = library_motion(&name) {
        return r;
    }
    let Ok(_turn) = s.gif.acquire().await else {
        return error(StatusCode::SERVICE_UNAVAILABLE, "the server is stopping");
    };
    let shared = s.clone();
    let made = tokio::task::spawn_blocking(move || {
        let e = &shared.entries[i];
        render_gif(e, &name, size).map(|b| (b, format!("{}_{name}.gif", e.name)))
    })
    .await;
    match made {
        Ok(Ok((bytes, file_name))) => file(bytes, "image/gif", file_name),
        Ok(Err(err)) => error(StatusCode::INTERNAL_SERVER_ERROR, format!("{err:#}")),
        Err(_) => error(StatusCode::INTERNAL_SERVER_ERROR, "the GIF renderer failed"),
    }
}

/// One play of motion `name` on `e` as a GIF of `size` pixels, as `animate` draws it.
fn render_gif(e: &Entry, name: &str, size: u32) -> anyhow::Result<Vec<u8>> {
    let frames = load_frames(name, &e.model, &e.avatar, GIF_FPS, None)?;
    let cams = plan_cameras(CameraMode::Auto, size, &e.model, &e.avatar, &frames)?;
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("motion.gif");
    let mut driver = Driver::new(&e.model, &e.avatar)?;
    let mut sink = Sink::open(&path)?;
    play(&mut driver, &frames, &cams, &mut sink, &|_| {})?;
    let out = sink.finish(GIF_FPS)?;
    Ok(std::fs::read(out)?)
}
