//! `punos serve`: the local server behind the web playground. A crate of its own, on the file
//! layer (`punos-files`) only, so it builds in seconds without the renderer: `cargo xtask serve`
//! runs it in-process.
//!
//! Serves the wasm bundle (a flat folder) and one shader file, pushes a server-sent event when
//! that file changes on disk, and accepts saves of it from the page. It listens on 127.0.0.1
//! only and answers only requests addressed to that origin, so neither other machines nor web
//! pages of other origins (DNS rebinding, cross-site requests) can read or write the file.
//!
//! Routes: `GET /` and `GET /<file>` (the bundle), `GET /shader`, `PUT /shader` (with
//! `If-Match`), `GET /library` (the names of the renderer's library files it was started
//! with, one per line) and `GET /library/<n>` (the n-th, read-only), `GET /events` (SSE:
//! `shader` events carry the new ETag, `library` events the library's).

use axum::body::Bytes;
use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::{header, HeaderMap, HeaderValue, Method, StatusCode};
use axum::middleware::{self, Next};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use punos_files::{save_atomic, FileEvent, FileWatch, WatchError};
use sha2::{Digest, Sha256};
use std::convert::Infallible;
use std::net::{Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::{watch, Mutex};
use tokio_stream::{Stream, StreamExt};
use tower_http::compression::{CompressionLayer, CompressionLevel};

/// The header naming the shader file (as given to `punos serve`) on `GET /shader`.
static SHADER_FILE: header::HeaderName = header::HeaderName::from_static("x-punos-file");

/// The port `punos serve` uses unless told otherwise.
pub const DEFAULT_PORT: u16 = 8421;

/// What to serve.
#[derive(Clone, Debug)]
pub struct Config {
    /// The bundle folder (index.html, the wasm and its JS glue).
    pub bundle: PathBuf,
    /// The shader file that the page shows, reloads and saves.
    pub shader: PathBuf,
    /// The renderer's library files composed below it, which the page shows and reloads
    /// but never saves (empty: the page uses the library built into it).
    pub library: Vec<PathBuf>,
    /// 0 picks a free port.
    pub port: u16,
}

#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("no web bundle at {0} (no index.html there): build it with `cargo xtask web`")]
    NoBundle(PathBuf),
    #[error("cannot read the shader {0}: {1}")]
    Shader(PathBuf, std::io::Error),
    #[error("cannot listen on 127.0.0.1:{0}: {1} (pick another with --port)")]
    Bind(u16, std::io::Error),
    #[error(transparent)]
    Watch(#[from] WatchError),
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// The version of the shader on disk the page last heard of; `None` while it is unreadable.
type Version = Option<String>;

struct Shared {
    bundle: PathBuf,
    shader: PathBuf,
    /// The shader's path as given, for the page to name it.
    shader_name: HeaderValue,
    /// `127.0.0.1:PORT` and `localhost:PORT`: the only Host values answered.
    hosts: [String; 2],
    /// Serialises saves, so that the If-Match check and the write are one step.
    save_lock: Mutex<()>,
    version: watch::Receiver<Version>,
    /// The library's files (absolute) and their names as given.
    library: Vec<(PathBuf, String)>,
    library_version: watch::Receiver<Version>,
}

/// A running server; dropping it stops it.
pub struct Server {
    addr: SocketAddr,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Server {
    /// Binds 127.0.0.1:`config.port` and serves on a thread of its own.
    pub fn start(config: Config) -> Result<Server, ServeError> {
        if !config.bundle.join("index.html").is_file() {
            return Err(ServeError::NoBundle(config.bundle));
        }
        let shader = std::path::absolute(&config.shader)?;
        let first = std::fs::read(&shader).map_err(|e| ServeError::Shader(shader.clone(), e))?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        let listener = runtime
            .block_on(tokio::net::TcpListener::bind((
                Ipv4Addr::LOCALHOST,
                config.port,
            )))
            .map_err(|e| ServeError::Bind(config.port, e))?;
        let addr = listener.local_addr()?;
        let (version_tx, version) = watch::channel(Some(etag(&first)));
        let watcher = watch_shader(&shader, version_tx)?;
        let library = config
            .library
            .iter()
            .map(|p| Ok((std::path::absolute(p)?, p.display().to_string())))
            .collect::<std::io::Result<Vec<_>>>()?;
        let (library_tx, library_version) = watch::channel(library_etag(&library));
        let library_watchers = watch_library(&library, library_tx)?;
        let shader_name = HeaderValue::from_str(&config.shader.display().to_string())
            .unwrap_or(HeaderValue::from_static("shader"));
        let shared = Arc::new(Shared {
            bundle: config.bundle,
            shader,
            shader_name,
            hosts: [
                format!("127.0.0.1:{}", addr.port()),
                format!("localhost:{}", addr.port()),
            ],
            save_lock: Mutex::new(()),
            version,
            library,
            library_version,
        });
        let (shutdown, stop) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("punos serve".into())
            .spawn(move || {
                let _watchers = (watcher, library_watchers);
                // Not a graceful shutdown: open event streams never end by themselves.
                runtime.block_on(async {
                    tokio::select! {
                        served = axum::serve(listener, router(shared)) => {
                            if let Err(e) = served {
                                eprintln!("punos serve: {e}");
                            }
                        }
                        _ = stop => {}
                    }
                });
                runtime.shutdown_timeout(Duration::from_millis(100));
            })?;
        Ok(Server {
            addr,
            shutdown: Some(shutdown),
            thread: Some(thread),
        })
    }

    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// `http://127.0.0.1:PORT/`, the page's address.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Blocks until the server stops (it does not by itself).
    pub fn wait(mut self) {
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// `punos serve` and `cargo xtask serve`: starts the server, prints `punos serving FILE at
/// URL` as the last line (the browser tests and scripts read the URL from it) and serves until
/// the process stops.
pub fn run(config: Config) -> Result<(), ServeError> {
    let shader = config.shader.clone();
    let server = Server::start(config)?;
    println!(
        "punos serving {} at {}  (Ctrl-C stops)",
        shader.display(),
        server.url()
    );
    server.wait();
    Ok(())
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Brotli or gzip, by the request's `Accept-Encoding` (tower-http sets `Content-Encoding` and
/// `Vary`; event streams and tiny bodies go as they are). Quality 5 rather than the codecs'
/// defaults: brotli's default (11) takes seconds over the 5.5 MB wasm on every page load,
/// quality 5 a fraction of one for nearly the same size.
fn compression() -> CompressionLayer {
    CompressionLayer::new().quality(CompressionLevel::Precise(5))
}

fn router(shared: Arc<Shared>) -> Router {
    Router::new()
        .route("/shader", get(get_shader).put(put_shader))
        .route("/library", get(library_names))
        .route("/library/{index}", get(library_file))
        .route("/events", get(events))
        .fallback(bundle_file)
        .layer(compression())
        .layer(DefaultBodyLimit::max(punos_files::MAX_SOURCE_BYTES))
        .layer(middleware::from_fn_with_state(shared.clone(), same_origin))
        .with_state(shared)
}

fn refuse(status: StatusCode, message: impl Into<String>) -> Response {
    let mut body = message.into();
    body.push('\n');
    (
        status,
        [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
        body,
    )
        .into_response()
}

/// Answers only requests addressed to this server's own loopback origin. A rebound DNS name
/// reaches 127.0.0.1 with a foreign Host; a cross-site request carries a foreign Origin.
async fn same_origin(State(shared): State<Arc<Shared>>, request: Request, next: Next) -> Response {
    let headers = request.headers();
    let host = headers.get(header::HOST).and_then(|h| h.to_str().ok());
    match host {
        Some(h) if shared.hosts.iter().any(|own| own == h) => {}
        Some(h) => {
            return refuse(
                StatusCode::FORBIDDEN,
                format!(
                    "Host `{h}` is not this server's origin ({}): refused against DNS rebinding",
                    shared.hosts[0]
                ),
            )
        }
        None => return refuse(StatusCode::BAD_REQUEST, "the request has no Host header"),
    }
    if let Some(origin) = headers.get(header::ORIGIN) {
        let own = origin.to_str().ok().is_some_and(|o| {
            shared
                .hosts
                .iter()
                .any(|h| o.strip_prefix("http://") == Some(h.as_str()))
        });
        if !own {
            return refuse(
                StatusCode::FORBIDDEN,
                format!(
                    "Origin `{}` is not this server's origin (http://{}): cross-origin requests are refused",
                    String::from_utf8_lossy(origin.as_bytes()),
                    shared.hosts[0]
                ),
            );
        }
    }
    next.run(request).await
}

/// A strong ETag of the file's bytes, `None` when it cannot be read.
fn file_etag(path: &Path) -> Version {
    std::fs::read(path).ok().map(|b| etag(&b))
}

fn etag(bytes: &[u8]) -> String {
    // The first 12 bytes of the digest are plenty to tell versions apart.
    format!("\"{:.24x}\"", Sha256::digest(bytes))
}

async fn get_shader(State(shared): State<Arc<Shared>>, headers: HeaderMap) -> Response {
    let bytes = match tokio::fs::read(&shared.shader).await {
        Ok(b) => b,
        Err(e) => {
            return refuse(
                StatusCode::NOT_FOUND,
                format!("cannot read {}: {e}", shared.shader.display()),
            )
        }
    };
    let tag = etag(&bytes);
    let not_modified = headers
        .get(header::IF_NONE_MATCH)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.split(',').any(|t| t.trim() == tag));
    let common = [
        (
            header::ETAG,
            HeaderValue::from_str(&tag).expect("hex in quotes"),
        ),
        (header::CACHE_CONTROL, HeaderValue::from_static("no-store")),
        (SHADER_FILE.clone(), shared.shader_name.clone()),
    ];
    if not_modified {
        return (StatusCode::NOT_MODIFIED, common).into_response();
    }
    (
        common,
        [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
        bytes,
    )
        .into_response()
}

async fn put_shader(
    State(shared): State<Arc<Shared>>,
    headers: HeaderMap,
    body: Bytes,
) -> Response {
    let Some(expected) = headers.get(header::IF_MATCH).and_then(|v| v.to_str().ok()) else {
        return refuse(
            StatusCode::PRECONDITION_REQUIRED,
            "a save needs If-Match with the ETag of the version it was made from",
        );
    };
    let text = match std::str::from_utf8(&body) {
        Ok(t) => t,
        Err(e) => {
            return refuse(
                StatusCode::BAD_REQUEST,
                format!("the shader must be UTF-8 text: {e}"),
            )
        }
    };
    let _guard = shared.save_lock.lock().await;
    let current = file_etag(&shared.shader);
    let matches = expected
        .split(',')
        .any(|t| current.as_deref() == Some(t.trim()));
    if !matches {
        return refuse(
            StatusCode::PRECONDITION_FAILED,
            format!(
                "{} changed on disk since this version was loaded (now {}); nothing was written",
                shared.shader.display(),
                current.as_deref().unwrap_or("unreadable")
            ),
        );
    }
    let path = shared.shader.clone();
    let bytes = text.as_bytes().to_vec();
    match tokio::task::spawn_blocking(move || save_atomic(&path, &bytes)).await {
        Ok(Ok(())) => (
            StatusCode::OK,
            [(header::ETAG, etag(text.as_bytes()))],
            "saved\n",
        )
            .into_response(),
        Ok(Err(e)) => refuse(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("cannot write {}: {e}", shared.shader.display()),
        ),
        Err(e) => refuse(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

/// `shader` events, each carrying the ETag of the new text (or `unavailable` with the reason
/// as data while the file cannot be read), and `library` events with the library's ETag
/// (all its files together). The first events are the current versions.
async fn events(
    State(shared): State<Arc<Shared>>,
) -> Sse<impl Stream<Item = Result<Event, Infallible>>> {
    let path = shared.shader.display().to_string();
    let shader = tokio_stream::wrappers::WatchStream::new(shared.version.clone()).map(move |v| {
        Ok(match v {
            Some(tag) => Event::default().event("shader").data(tag),
            None => Event::default()
                .event("unavailable")
                .data(format!("{path} cannot be read")),
        })
    });
    let library = tokio_stream::wrappers::WatchStream::new(shared.library_version.clone())
        .filter_map(|v| v.map(|tag| Ok(Event::default().event("library").data(tag))));
    Sse::new(shader.merge(library)).keep_alive(KeepAlive::default())
}

/// The library's files by name, one per line, in the order they are composed.
async fn library_names(State(shared): State<Arc<Shared>>) -> Response {
    let mut names = String::new();
    for (_, name) in &shared.library {
        names.push_str(name);
        names.push('\n');
    }
    (
        [
            (header::CONTENT_TYPE, "text/plain; charset=utf-8"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        names,
    )
        .into_response()
}

/// One of the library's files, by its place in [`library_names`]; nothing else on disk.
async fn library_file(
    State(shared): State<Arc<Shared>>,
    axum::extract::Path(index): axum::extract::Path<String>,
) -> Response {
    let Some((path, name)) = index
        .parse::<usize>()
        .ok()
        .and_then(|i| shared.library.get(i))
    else {
        return refuse(
            StatusCode::NOT_FOUND,
            format!(
                "/library/{index}: the library has {} files, numbered from 0",
                shared.library.len()
            ),
        );
    };
    match tokio::fs::read(path).await {
        Ok(bytes) => (
            [
                (
                    header::CONTENT_TYPE,
                    HeaderValue::from_static("text/plain; charset=utf-8"),
                ),
                (header::CACHE_CONTROL, HeaderValue::from_static("no-store")),
                (
                    SHADER_FILE.clone(),
                    HeaderValue::from_str(name).unwrap_or(HeaderValue::from_static("library")),
                ),
            ],
            bytes,
        )
            .into_response(),
        Err(e) => refuse(StatusCode::NOT_FOUND, format!("cannot read {name}: {e}")),
    }
}

/// One ETag over the library's files (None when there are none or one cannot be read).
fn library_etag(library: &[(PathBuf, String)]) -> Version {
    if library.is_empty() {
        return None;
    }
    let mut all = Vec::new();
    for (path, _) in library {
        all.extend(std::fs::read(path).ok()?);
        all.push(0);
    }
    Some(etag(&all))
}

/// Publishes each new version of the library, as the one file watcher sees its files.
fn watch_library(
    library: &[(PathBuf, String)],
    version: watch::Sender<Version>,
) -> Result<Vec<FileWatch>, WatchError> {
    let version = Arc::new(version);
    library
        .iter()
        .map(|(path, _)| {
            let (all, version) = (library.to_vec(), version.clone());
            FileWatch::new(path, move |event| {
                if let FileEvent::Changed(_) | FileEvent::Unavailable(_) = event {
                    let now = library_etag(&all);
                    version.send_if_modified(|v| {
                        let changed = *v != now;
                        *v = now;
                        changed
                    });
                }
            })
        })
        .collect()
}

/// Publishes each new version of the shader file, as the one file watcher sees it.
fn watch_shader(shader: &Path, version: watch::Sender<Version>) -> Result<FileWatch, WatchError> {
    FileWatch::new(shader, move |event| {
        let now = match event {
            FileEvent::Changed(text) => Some(etag(text.as_bytes())),
            FileEvent::Unavailable(_) => None,
            FileEvent::Saved | FileEvent::SaveFailed(_) => return,
        };
        version.send_if_modified(|v| {
            let changed = *v != now;
            *v = now;
            changed
        });
    })
}

/// Files of the bundle, by plain name only: no sub-folders, no dot-files, no symlinks.
async fn bundle_file(
    State(shared): State<Arc<Shared>>,
    method: Method,
    uri: axum::http::Uri,
) -> Response {
    if method != Method::GET && method != Method::HEAD {
        let mut response = refuse(
            StatusCode::METHOD_NOT_ALLOWED,
            format!(
                "{method} {}: only /shader can be written; the bundle is read-only",
                uri.path()
            ),
        );
        response
            .headers_mut()
            .insert(header::ALLOW, HeaderValue::from_static("GET, HEAD"));
        return response;
    }
    let raw = uri.path();
    let decoded = match percent_decode(raw) {
        Some(d) => d,
        None => return refuse(StatusCode::BAD_REQUEST, format!("`{raw}`: malformed path")),
    };
    let name = decoded.strip_prefix('/').unwrap_or(&decoded);
    let name = if name.is_empty() { "index.html" } else { name };
    if name
        .split(['/', '\\'])
        .any(|segment| segment == ".." || segment == ".")
        || name.contains('\0')
        || name.contains(':')
    {
        return refuse(
            StatusCode::BAD_REQUEST,
            format!("`{raw}`: path traversal refused"),
        );
    }
    let plain = !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    let path = shared.bundle.join(name);
    let regular = plain
        && tokio::fs::symlink_metadata(&path)
            .await
            .is_ok_and(|m| m.file_type().is_file());
    if !regular {
        return refuse(StatusCode::NOT_FOUND, format!("`{raw}`: not in the bundle"));
    }
    match tokio::fs::read(&path).await {
        Ok(bytes) => (
            [
                (header::CONTENT_TYPE, content_type(name)),
                (header::CACHE_CONTROL, "no-cache"),
                (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
            ],
            bytes,
        )
            .into_response(),
        Err(e) => refuse(StatusCode::NOT_FOUND, format!("`{raw}`: {e}")),
    }
}

fn content_type(name: &str) -> &'static str {
    match name.rsplit('.').next().unwrap_or("") {
        "html" => "text/html; charset=utf-8",
        "js" => "text/javascript; charset=utf-8",
        "wasm" => "application/wasm",
        "css" => "text/css; charset=utf-8",
        "json" => "application/json",
        "svg" => "image/svg+xml",
        "png" => "image/png",
        "ico" => "image/x-icon",
        _ => "application/octet-stream",
    }
}

/// `%XX` decoding; `None` for a bad escape or a result that is not UTF-8.
fn percent_decode(path: &str) -> Option<String> {
    // percent-encoding passes a malformed escape through as it is; punos refuses it.
    let well_formed = path
        .split('%')
        .skip(1)
        .all(|rest| rest.len() >= 2 && rest.as_bytes()[..2].iter().all(u8::is_ascii_hexdigit));
    if !well_formed {
        return None;
    }
    percent_encoding::percent_decode_str(path)
        .decode_utf8()
        .ok()
        .map(|s| s.into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("/a%2e%2E/b").as_deref(), Some("/a../b"));
        assert_eq!(percent_decode("/%zz"), None);
        assert_eq!(percent_decode("/%2"), None);
        assert_eq!(percent_decode("/%ff"), None);
    }

    #[test]
    fn etags_differ_with_content() {
        assert_eq!(etag(b"a"), etag(b"a"));
        assert_ne!(etag(b"a"), etag(b"b"));
        assert!(etag(b"a").starts_with('"') && etag(b"a").ends_with('"'));
    }
}
