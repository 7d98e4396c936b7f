//! `smalpets serve`: the viewer page, each avatar's payload and its downloads over HTTP
//! on loopback (another host only when asked).
//!
//! Everything it serves is in memory or made on request: the page is embedded, the
//! payloads are built at start, and the PLY, GLB and GIF downloads are written from
//! the loaded avatars; no request names a file, so none can reach outside. Rigged GLBs
//! and GIFs are made on the blocking pool, GIFs (the costliest) one at a time.
//!
//! With fitting allowed ([`FitSettings`]), `POST /api/fits` takes a photo or an asset
//! (size-limited, its type read from its first bytes, never from its name), fits it on a
//! thread of its own, one fit at a time, and adds the avatar to the list when done;
//! `GET /api/fits/N` tells the page how far it got. The avatar list only ever grows, and
//! an avatar is never changed once listed, so concurrent clients see whole avatars.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, RwLock};

use axum::Router;
use axum::body::Bytes;
use axum::extract::{Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde::Deserialize;
use smalpets_export::{Clip, rigged_glb};
use smalpets_fit::options::FitOptions;
use smalpets_pipeline::events::{Cancel, Event};
use smalpets_pipeline::photo::PhotoInput;
use smalpets_pipeline::playback::{load_frames, write_motion};
use smalpets_pipeline::stage::CameraMode;
use smalpets_pipeline::{FitInput, FitRequest, fit_avatar};
use smalpets_rig::avatar::Avatar;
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

/// How uploads are fitted: the body model, the options (a preset's), the shape family
/// and the folder the fits go into (each upload and its avatar folder, kept).
pub struct FitSettings {
    pub model: Arc<BodyModel>,
    pub options: FitOptions,
    pub family: String,
    pub dir: PathBuf,
    pub model_source: String,
}

/// Largest upload accepted (bytes): a large phone photo or a textured asset.
pub const MAX_UPLOAD: usize = 64 << 20;

/// How far one upload's fit got.
#[derive(Clone, Default, serde::Serialize)]
struct Job {
    state: &'static str,
    step: String,
    stage: String,
    iter: usize,
    total: usize,
    message: String,
    avatar: Option<usize>,
}

struct Fitting {
    settings: FitSettings,
    jobs: Mutex<Vec<Job>>,
    busy: AtomicBool,
}

struct Shared {
    entries: RwLock<Vec<Arc<Entry>>>,
    page: String,
    gif: Semaphore,
    fit: Option<Fitting>,
}

impl Shared {
    fn entry(&self, id: &str) -> Result<Arc<Entry>, Response> {
        let entries = self
            .entries
            .read()
            .expect("no writer panics holding the list");
        id.parse::<usize>()
            .ok()
            .and_then(|i| entries.get(i).cloned())
            .ok_or_else(|| error(StatusCode::NOT_FOUND, format!("no avatar `{id}`")))
    }
}

/// GIF sides the server renders (pixels).
const GIF_SIDES: std::ops::RangeInclusive<u32> = 64..=512;
/// Frame rate of the GIF downloads.
const GIF_FPS: f32 = 15.0;

/// The routes over `entries`; uploads are fitted with `fit` when it is given.
pub fn router(entries: Vec<Entry>, fit: Option<FitSettings>) -> Router {
    let shared = Arc::new(Shared {
        entries: RwLock::new(entries.into_iter().map(Arc::new).collect()),
        page: crate::page::served(),
        gif: Semaphore::new(1),
        fit: fit.map(|settings| Fitting {
            settings,
            jobs: Mutex::new(Vec::new()),
            busy: AtomicBool::new(false),
        }),
    });
    Router::new()
        .route("/", get(page))
        .route("/index.html", get(page))
        .route("/api/config", get(config))
        .route("/api/avatars", get(list))
        .route("/api/avatars/{id}/payload", get(payload))
        .route("/api/avatars/{id}/avatar.ply", get(ply))
        .route("/api/avatars/{id}/avatar.glb", get(glb))
        .route("/api/avatars/{id}/motion.gif", get(gif))
        .route("/api/fits", post(upload))
        .route("/api/fits/{id}", get(job))
        .fallback(|| async { (StatusCode::NOT_FOUND, "no such page\n") })
        .with_state(shared)
}

/// A running server.
pub struct Server {
    addr: SocketAddr,
    thread: std::thread::JoinHandle<std::io::Result<()>>,
}

impl Server {
    /// Binds `addr` (port 0: any free port) and serves `entries` on a thread of its own,
    /// fitting uploads with `fit` when given.
    pub fn start(
        entries: Vec<Entry>,
        fit: Option<FitSettings>,
        addr: SocketAddr,
    ) -> anyhow::Result<Self> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_io()
            .enable_time()
            .build()?;
        let listener = runtime
            .block_on(tokio::net::TcpListener::bind(addr))
            .map_err(|e| anyhow::anyhow!("cannot listen on {addr}: {e}"))?;
        let addr = listener.local_addr()?;
        let app = router(entries, fit);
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

fn json(v: serde_json::Value) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], v.to_string()).into_response()
}

async fn config(State(s): State<Arc<Shared>>) -> Response {
    json(serde_json::json!({"allow_fit": s.fit.is_some(), "max_upload_bytes": MAX_UPLOAD}))
}

async fn list(State(s): State<Arc<Shared>>) -> Response {
    let entries = s.entries.read().expect("no writer panics holding the list");
    let list: Vec<_> = entries
        .iter()
        .enumerate()
        .map(|(i, e)| {
            serde_json::json!({"id": i, "name": e.name, "gaussians": e.avatar.gaussians.len()})
        })
        .collect();
    json(serde_json::Value::Array(list))
}

async fn payload(State(s): State<Arc<Shared>>, Path(id): Path<String>) -> Response {
    match s.entry(&id) {
        Ok(e) => file(
            e.payload.clone(),
            "application/octet-stream",
            format!("{}.spv", e.name),
        ),
        Err(r) => r,
    }
}

async fn ply(State(s): State<Arc<Shared>>, Path(id): Path<String>) -> Response {
    let e = match s.entry(&id) {
        Ok(e) => e,
        Err(r) => return r,
    };
    let mut bytes = Vec::new();
    match smalpets_splat::write_ply_to(&mut bytes, &e.avatar.gaussians) {
        Ok(()) => file(bytes, "application/octet-stream", format!("{}.ply", e.name)),
        Err(err) => error(StatusCode::INTERNAL_SERVER_ERROR, err.to_string()),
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
    let e = match s.entry(&id) {
        Ok(e) => e,
        Err(r) => return r,
    };
    let m = match q.motion.as_deref().map(library_motion).transpose() {
        Ok(m) => m,
        Err(r) => return r,
    };
    let file_name = format!("{}.glb", e.name);
    made("model/gltf-binary", file_name, move || {
        let clips = match m {
            Some(m) => vec![Clip {
                name: m.name().to_string(),
                fps: 24.0,
                frames: m.frames_on(&e.model, &e.avatar, 24.0, None)?,
            }],
            None => Vec::new(),
        };
        Ok(rigged_glb(&e.model, &e.avatar, &clips)?)
    })
    .await
}

async fn gif(
    State(s): State<Arc<Shared>>,
    Path(id): Path<String>,
    Query(q): Query<MotionQuery>,
) -> Response {
    let e = match s.entry(&id) {
        Ok(e) => e,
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
    let file_name = format!("{}_{name}.gif", e.name);
    made("image/gif", file_name, move || render_gif(&e, &name, size)).await
}

/// The bytes `make` writes, made on the blocking pool (a rigged GLB or a GIF takes
/// long enough to stall the server's two threads), as a download; a 500 if it fails.
async fn made(
    kind: &'static str,
    file_name: String,
    make: impl FnOnce() -> anyhow::Result<Vec<u8>> + Send + 'static,
) -> Response {
    match tokio::task::spawn_blocking(make).await {
        Ok(Ok(bytes)) => file(bytes, kind, file_name),
        Ok(Err(err)) => error(StatusCode::INTERNAL_SERVER_ERROR, format!("{err:#}")),
        Err(_) => error(
            StatusCode::INTERNAL_SERVER_ERROR,
            "the server failed making it",
        ),
    }
}

/// One play of motion `name` on `e` as a GIF of `size` pixels, as `animate` draws it.
fn render_gif(e: &Entry, name: &str, size: u32) -> anyhow::Result<Vec<u8>> {
    let frames = load_frames(name, &e.model, &e.avatar, GIF_FPS, None)?;
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("motion.gif");
    let (out, _) = write_motion(
        &e.model,
        &e.avatar,
        &frames,
        CameraMode::Auto,
        size,
        GIF_FPS,
        &path,
        &|_| {},
    )?;
    Ok(std::fs::read(out)?)
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct UploadQuery {
    /// The file's name on the user's machine: only its stem names the avatar.
    name: Option<String>,
}

/// What an upload is, from its first bytes: the extension the fit reads it by.
fn upload_kind(bytes: &[u8], name: &str) -> Option<&'static str> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some("png")
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        Some("jpg")
    } else if bytes.starts_with(b"glTF") {
        Some("glb")
    } else if bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r\n") {
        Some("ply")
    } else if name.to_ascii_lowercase().ends_with(".obj")
        && std::str::from_utf8(bytes).is_ok_and(|t| t.lines().any(|l| l.starts_with("v ")))
    {
        Some("obj")
    } else {
        None
    }
}

/// The part of an uploaded file's name that may name a folder: letters, digits, `-`
/// and `_` of its stem, at most 40 of them.
fn safe_stem(name: &str) -> String {
    let stem = std::path::Path::new(name)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let clean: String = stem
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '_')
        .take(40)
        .collect();
    if clean.is_empty() {
        "upload".into()
    } else {
        clean
    }
}

async fn upload(
    State(s): State<Arc<Shared>>,
    Query(q): Query<UploadQuery>,
    request: axum::extract::Request,
) -> Response {
    let Some(fit) = &s.fit else {
        return error(
            StatusCode::FORBIDDEN,
            "this server does not fit uploads (start it with --allow-fit)",
        );
    };
    let too_large = || {
        error(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!("uploads are limited to {} MB", MAX_UPLOAD >> 20),
        )
    };
    // Refused from its stated length before a byte of it is read.
    let stated = request
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok()?.parse::<usize>().ok());
    if stated.is_some_and(|n| n > MAX_UPLOAD) {
        return too_large();
    }
    let body: Bytes = match axum::body::to_bytes(request.into_body(), MAX_UPLOAD).await {
        Ok(b) => b,
        Err(_) => return too_large(),
    };
    let name = q.name.unwrap_or_default();
    let Some(ext) = upload_kind(&body, &name) else {
        return error(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "the upload is not a PNG or JPEG photo, nor a GLB, OBJ or PLY asset",
        );
    };
    if fit.busy.swap(true, Ordering::SeqCst) {
        return error(
            StatusCode::CONFLICT,
            "a fit is already running: try again when it ends",
        );
    }
    let id = {
        let mut jobs = fit.jobs.lock().expect("no job update panics");
        jobs.push(Job {
            state: "running",
            ..Job::default()
        });
        jobs.len() - 1
    };
    let stem = format!("{id:03}-{}", safe_stem(&name));
    let input = fit
        .settings
        .dir
        .join("uploads")
        .join(format!("{stem}.{ext}"));
    let saved = std::fs::create_dir_all(input.parent().expect("joined"))
        .and_then(|()| std::fs::write(&input, &body));
    if let Err(e) = saved {
        fit.busy.store(false, Ordering::SeqCst);
        let message = format!(
            "cannot keep the upload in {}: {e}",
            fit.settings.dir.display()
        );
        set(&s, id, |j| {
            j.state = "failed";
            j.message = message.clone();
        });
        return error(StatusCode::INTERNAL_SERVER_ERROR, message);
    }
    let shared = s.clone();
    std::thread::spawn(move || run_fit(&shared, id, input, stem));
    (
        StatusCode::ACCEPTED,
        [(header::CONTENT_TYPE, "application/json")],
        serde_json::json!({"job": id}).to_string(),
    )
        .into_response()
}

/// Updates job `id`.
fn set(s: &Shared, id: usize, f: impl FnOnce(&mut Job)) {
    if let Some(fit) = &s.fit {
        f(&mut fit.jobs.lock().expect("no job update panics")[id]);
    }
}

/// Fits the upload at `input` into the fits folder, then lists its avatar.
fn run_fit(s: &Shared, id: usize, input: PathBuf, stem: String) {
    let fit = s.fit.as_ref().expect("only started with fitting on");
    let st = &fit.settings;
    let photo = matches!(
        input.extension().and_then(|e| e.to_str()),
        Some("png" | "jpg")
    );
    let request = FitRequest {
        input: if photo {
            FitInput::Photo(PhotoInput {
                image: input.clone(),
                mask: None,
                rect: None,
                keypoints: None,
                seg_model: None,
                canonical: false,
            })
        } else {
            FitInput::Asset(input.clone())
        },
        family: st.family.clone(),
        options: st.options.clone(),
        output: st.dir.join(&stem),
        checkpoint_every: 0,
        resume: false,
        model_source: st.model_source.clone(),
    };
    let on = |e: Event| match e {
        Event::Step(step) => set(s, id, |j| j.step = step.into()),
        Event::Train(p) => set(s, id, |j| {
            j.stage = p.stage.into();
            (j.iter, j.total) = (p.iter, p.total);
        }),
        Event::Tick { done, total, .. } => set(s, id, |j| (j.iter, j.total) = (done, total)),
        Event::Note(_) | Event::Warning(_) => {}
    };
    let done = fit_avatar(&st.model, &request, &on, &Cancel::new()).and_then(|summary| {
        let path = summary.output.join("avatar.safetensors");
        let avatar = Avatar::load(&path)?;
        let payload = crate::payload::build(&st.model, &avatar, &motion::library(), &stem)?;
        let mut entries = s
            .entries
            .write()
            .expect("no writer panics holding the list");
        entries.push(Arc::new(Entry {
            name: stem.clone(),
            avatar,
            model: st.model.clone(),
            payload,
        }));
        Ok(entries.len() - 1)
    });
    set(s, id, |j| match done {
        Ok(index) => {
            j.state = "done";
            j.avatar = Some(index);
        }
        Err(e) => {
            j.state = "failed";
            j.message = format!("{e:#}");
        }
    });
    fit.busy.store(false, Ordering::SeqCst);
}

async fn job(State(s): State<Arc<Shared>>, Path(id): Path<String>) -> Response {
    let Some(fit) = &s.fit else {
        return error(StatusCode::NOT_FOUND, "this server does not fit uploads");
    };
    let jobs = fit.jobs.lock().expect("no job update panics");
    match id.parse::<usize>().ok().and_then(|i| jobs.get(i)) {
        Some(j) => json(serde_json::to_value(j).expect("a job is plain data")),
        None => error(StatusCode::NOT_FOUND, format!("no fit `{id}`")),
    }
}
