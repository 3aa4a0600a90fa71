//! The axum application: pages, assets, the websocket and the JSON API.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use axum::Router;
use axum::body::Bytes;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, Query, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{get, post, put};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use tokio::sync::broadcast::error::RecvError;
use vision::{Calibration, HsvRange};

use crate::calib::{CalibError, CalibrationSession};
use crate::message::{Control, tagged};
use crate::player::{self, Hub, Outgoing, Published};
use crate::source::{Frame, FrameSource};

/// Why serving stopped. The messages include the OS error's text, so
/// `source()` does not also return it (an error chain printer would print
/// it twice).
#[derive(Debug, thiserror::Error)]
pub enum WebError {
    #[error("cannot listen on {addr}: {error}")]
    Bind {
        addr: SocketAddr,
        error: std::io::Error,
    },
    #[error("server failed: {0}")]
    Io(std::io::Error),
}

impl From<std::io::Error> for WebError {
    fn from(e: std::io::Error) -> Self {
        WebError::Io(e)
    }
}

#[derive(Clone)]
struct AppState {
    hub: Arc<Hub>,
    calib: Arc<Mutex<CalibrationSession>>,
}

/// The web UI: build it, give it a frame and a source, serve it.
pub struct App {
    state: AppState,
}

impl App {
    /// `calibration` is what `calibration_path` holds now (or the defaults);
    /// the calibration page saves to `calibration_path`.
    pub fn new(calibration_path: PathBuf, calibration: Calibration) -> Self {
        App {
            state: AppState {
                hub: Arc::new(Hub::new()),
                calib: Arc::new(Mutex::new(CalibrationSession::new(
                    calibration_path,
                    calibration,
                ))),
            },
        }
    }

    /// The frame the calibration page works on.
    pub fn set_calibration_frame(&self, frame: Frame, origin: String) {
        if let Ok(mut c) = self.state.calib.lock() {
            c.set_frame(frame, origin);
        }
    }

    /// The calibration as edited on the page, live.
    pub fn calibration_handle(&self) -> Arc<Mutex<Calibration>> {
        self.state
            .calib
            .lock()
            .map(|c| c.shared())
            .unwrap_or_else(|_| Arc::new(Mutex::new(Calibration::default())))
    }

    /// Play `source` on the live view (starts the player thread).
    pub fn play(&self, source: Box<dyn FrameSource>) {
        let cal = self.calibration_handle();
        player::spawn(source, self.state.hub.clone(), cal);
    }

    pub fn router(&self) -> Router {
        Router::new()
            .route("/", get(|| async { Html(assets::INDEX_HTML) }))
            .route("/calibrate", get(|| async { Html(assets::CALIBRATE_HTML) }))
            .route("/assets/{file}", get(asset))
            .route(
                "/favicon.ico",
                get(|| async {
                    (
                        [(header::CONTENT_TYPE, "image/svg+xml")],
                        assets::FAVICON_SVG,
                    )
                }),
            )
            .route("/ws", get(ws))
            .route("/api/status", get(status))
            .route("/api/tick", get(latest_tick))
            .route("/api/control", post(control))
            .route("/api/calibration", get(calibration))
            .route("/api/calibration/frame.png", get(calibration_frame))
            .route("/api/calibration/mask.png", get(mask))
            .route("/api/calibration/detections", get(detections))
            .route("/api/calibration/colours/{name}", put(set_colour))
            .route("/api/calibration/click", post(click))
            .route("/api/calibration/forget", post(forget))
            .route("/api/calibration/corners", put(set_corners))
            .route("/api/calibration/plate", put(set_plate))
            .route("/api/calibration/save", post(save))
            .route("/api/calibration/reload", post(reload))
            .route("/api/calibration/use-live-frame", post(use_live_frame))
            .with_state(self.state.clone())
    }

    /// Serve until Ctrl-C. `on_listening` gets the bound address (port 0
    /// picks a free one).
    pub fn serve(
        self,
        addr: SocketAddr,
        on_listening: impl FnOnce(SocketAddr),
    ) -> Result<(), WebError> {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()?;
        rt.block_on(async move {
            let listener = tokio::net::TcpListener::bind(addr)
                .await
                .map_err(|error| WebError::Bind { addr, error })?;
            on_listening(listener.local_addr()?);
            axum::serve(listener, self.router())
                .with_graceful_shutdown(async {
                    let _ = tokio::signal::ctrl_c().await;
                })
                .await?;
            Ok(())
        })
    }
}

mod assets {
    pub const INDEX_HTML: &str = include_str!("../assets/index.html");
    pub const CALIBRATE_HTML: &str = include_str!("../assets/calibrate.html");
    pub const FAVICON_SVG: &str = "<svg xmlns='http://www.w3.org/2000/svg' viewBox='0 0 16 16'><rect width='16' height='16' fill='#2c6b3a'/><circle cx='8' cy='8' r='4' fill='#e0302a'/></svg>";
    pub const FILES: &[(&str, &str, &str)] = &[
        (
            "style.css",
            "text/css; charset=utf-8",
            include_str!("../assets/style.css"),
        ),
        (
            "common.js",
            "text/javascript; charset=utf-8",
            include_str!("../assets/common.js"),
        ),
        (
            "live.js",
            "text/javascript; charset=utf-8",
            include_str!("../assets/live.js"),
        ),
        (
            "calibrate.js",
            "text/javascript; charset=utf-8",
            include_str!("../assets/calibrate.js"),
        ),
    ];
}

async fn asset(Path(file): Path<String>) -> Response {
    match assets::FILES.iter().find(|(name, _, _)| *name == file) {
        Some((_, mime, body)) => ([(header::CONTENT_TYPE, *mime)], *body).into_response(),
        None => ApiError::new(StatusCode::NOT_FOUND, format!("no asset {file:?}")).into_response(),
    }
}

/// An error for the page: status code and `{"error": message}`.
struct ApiError {
    status: StatusCode,
    message: String,
}

impl ApiError {
    fn new(status: StatusCode, message: impl Into<String>) -> Self {
        ApiError {
            status,
            message: message.into(),
        }
    }
    fn bad(message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, message)
    }
}

impl From<CalibError> for ApiError {
    fn from(e: CalibError) -> Self {
        let status = match e {
            CalibError::BadRequest(_) => StatusCode::BAD_REQUEST,
            CalibError::NoFrame(_) => StatusCode::CONFLICT,
            CalibError::Save(_) => StatusCode::INTERNAL_SERVER_ERROR,
        };
        ApiError::new(status, e.to_string())
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::json!({ "error": self.message });
        (self.status, axum::Json(body)).into_response()
    }
}

fn parse_body<T: DeserializeOwned>(body: &Bytes) -> Result<T, ApiError> {
    serde_json::from_slice(body).map_err(|e| ApiError::bad(format!("bad JSON body: {e}")))
}

fn session(st: &AppState) -> Result<std::sync::MutexGuard<'_, CalibrationSession>, ApiError> {
    st.calib.lock().map_err(|_| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "calibration lock poisoned",
        )
    })
}

fn json(v: impl serde::Serialize) -> Response {
    axum::Json(v).into_response()
}

async fn status(State(st): State<AppState>) -> Response {
    json(st.hub.status())
}

async fn latest_tick(State(st): State<AppState>) -> Response {
    match st.hub.latest() {
        Some(p) => ([(header::CONTENT_TYPE, "application/json")], p.json.clone()).into_response(),
        None => ApiError::new(StatusCode::NOT_FOUND, "no tick yet").into_response(),
    }
}

async fn control(State(st): State<AppState>, body: Bytes) -> Result<Response, ApiError> {
    let text = std::str::from_utf8(&body).map_err(|_| ApiError::bad("body is not UTF-8"))?;
    let c = Control::parse(text).map_err(ApiError::bad)?;
    st.hub
        .control(c)
        .map_err(|e| ApiError::new(StatusCode::CONFLICT, e))?;
    Ok(json(serde_json::json!({ "ok": true })))
}

async fn calibration(State(st): State<AppState>) -> Result<Response, ApiError> {
    Ok(json(session(&st)?.view()))
}

async fn calibration_frame(State(st): State<AppState>) -> Result<Response, ApiError> {
    let s = session(&st)?;
    let frame = s.frame().ok_or_else(|| {
        ApiError::new(
            StatusCode::NOT_FOUND,
            "no calibration frame (start serve with --image FILE)",
        )
    })?;
    let png = crate::imaging::encode_png(frame)
        .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, e))?;
    Ok((
        [
            (header::CONTENT_TYPE, "image/png"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        png,
    )
        .into_response())
}

#[derive(Deserialize)]
struct MaskQuery {
    colour: Option<String>,
}

async fn mask(
    State(st): State<AppState>,
    Query(q): Query<MaskQuery>,
) -> Result<Response, ApiError> {
    let name = q
        .colour
        .ok_or_else(|| ApiError::bad("missing ?colour=NAME"))?;
    let colour = CalibrationSession::parse_colour(&name)?;
    let (png, count) = session(&st)?.mask_png(colour)?;
    let mut resp = (
        [
            (header::CONTENT_TYPE, "image/png"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        png,
    )
        .into_response();
    resp.headers_mut()
        .insert("x-mask-pixels", HeaderValue::from(count as u64));
    Ok(resp)
}

async fn detections(State(st): State<AppState>) -> Result<Response, ApiError> {
    let mut s = session(&st)?;
    Ok(json(s.detect()?))
}

async fn set_colour(
    State(st): State<AppState>,
    Path(name): Path<String>,
    body: Bytes,
) -> Result<Response, ApiError> {
    let colour = CalibrationSession::parse_colour(&name)?;
    let range: HsvRange = parse_body(&body)?;
    let mut s = session(&st)?;
    s.set_colour(colour, range)?;
    Ok(json(s.view()))
}

#[derive(Deserialize)]
struct ClickBody {
    colour: String,
    x: f64,
    y: f64,
}

async fn click(State(st): State<AppState>, body: Bytes) -> Result<Response, ApiError> {
    let b: ClickBody = parse_body(&body)?;
    let colour = CalibrationSession::parse_colour(&b.colour)?;
    let mut s = session(&st)?;
    let outcome = s.click(colour, b.x, b.y)?;
    Ok(json(
        serde_json::json!({ "click": outcome, "calibration": s.view() }),
    ))
}

#[derive(Deserialize)]
struct ForgetBody {
    colour: String,
}

async fn forget(State(st): State<AppState>, body: Bytes) -> Result<Response, ApiError> {
    let b: ForgetBody = parse_body(&body)?;
    let colour = CalibrationSession::parse_colour(&b.colour)?;
    let mut s = session(&st)?;
    s.forget_clicks(colour);
    Ok(json(s.view()))
}

#[derive(Deserialize)]
struct CornersBody {
    corners_px: [[f64; 2]; 4],
}

async fn set_corners(State(st): State<AppState>, body: Bytes) -> Result<Response, ApiError> {
    let b: CornersBody = parse_body(&body)?;
    let mut s = session(&st)?;
    s.set_corners(b.corners_px)?;
    Ok(json(s.view()))
}

#[derive(Deserialize)]
struct PlateBody {
    heading_offset_deg: f64,
}

async fn set_plate(State(st): State<AppState>, body: Bytes) -> Result<Response, ApiError> {
    let b: PlateBody = parse_body(&body)?;
    let mut s = session(&st)?;
    s.set_heading_offset(b.heading_offset_deg)?;
    Ok(json(s.view()))
}

async fn save(State(st): State<AppState>) -> Result<Response, ApiError> {
    let mut s = session(&st)?;
    let out = s.save()?;
    Ok(json(
        serde_json::json!({ "saved": out, "calibration": s.view() }),
    ))
}

async fn reload(State(st): State<AppState>) -> Result<Response, ApiError> {
    let mut s = session(&st)?;
    s.reload()?;
    Ok(json(s.view()))
}

async fn use_live_frame(State(st): State<AppState>) -> Result<Response, ApiError> {
    let frame = st.hub.latest_frame().ok_or_else(|| {
        ApiError::new(
            StatusCode::CONFLICT,
            "the live source has not produced a frame image yet",
        )
    })?;
    let origin = match st.hub.latest() {
        Some(p) => format!("live frame {}", p.frame),
        None => "live frame".into(),
    };
    let mut s = session(&st)?;
    s.set_frame(frame, origin);
    Ok(json(s.view()))
}

async fn ws(upgrade: WebSocketUpgrade, State(st): State<AppState>) -> Response {
    upgrade.on_upgrade(move |socket| socket_loop(socket, st))
}

async fn send_published(socket: &mut WebSocket, p: &Published) -> Result<(), axum::Error> {
    if let Some(img) = &p.image {
        socket.send(Message::Binary(img.clone())).await?;
    }
    socket.send(Message::Text(p.json.clone().into())).await
}

async fn socket_loop(mut socket: WebSocket, st: AppState) {
    let mut rx = st.hub.tx.subscribe();
    let hello = tagged("status", &st.hub.status());
    if socket.send(Message::Text(hello.into())).await.is_err() {
        return;
    }
    let hub = st.hub.clone();
    let first = tokio::task::spawn_blocking(move || hub.latest_for_new_page())
        .await
        .ok()
        .flatten();
    if let Some(p) = first {
        if send_published(&mut socket, &p).await.is_err() {
            return;
        }
    }
    loop {
        tokio::select! {
            msg = rx.recv() => {
                let sent = match msg {
                    Ok(Outgoing::Tick(p)) => send_published(&mut socket, &p).await,
                    Ok(Outgoing::Status(s)) => socket.send(Message::Text(s.into())).await,
                    // A slow page skips frames rather than falling behind.
                    Err(RecvError::Lagged(_)) => match st.hub.latest() {
                        Some(p) => send_published(&mut socket, &p).await,
                        None => Ok(()),
                    },
                    Err(RecvError::Closed) => break,
                };
                if sent.is_err() {
                    break;
                }
            }
            incoming = socket.recv() => match incoming {
                Some(Ok(Message::Text(t))) => {
                    if let Err(e) = Control::parse(t.as_str()).and_then(|c| st.hub.control(c)) {
                        let m = serde_json::json!({ "type": "error", "message": e }).to_string();
                        if socket.send(Message::Text(m.into())).await.is_err() {
                            break;
                        }
                    }
                }
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => {}
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::body::Body;
    use axum::http::Request;
    use http_body_util::BodyExt;
    use tower::ServiceExt;

    fn app(dir: &str) -> (App, PathBuf) {
        let d =
            std::env::temp_dir().join(format!("touchline-web-srv-{dir}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let path = d.join("cal.toml");
        let app = App::new(path.clone(), Calibration::default());
        // 20 x 10: yellow left half, grey right half.
        let mut rgb = Vec::new();
        for _ in 0..10 {
            for x in 0..20 {
                rgb.extend_from_slice(if x < 10 {
                    &[230, 210, 30]
                } else {
                    &[90, 90, 90]
                });
            }
        }
        app.set_calibration_frame(Frame::new(20, 10, rgb).unwrap(), "test".into());
        (app, path)
    }

    async fn call(
        app: &App,
        method: &str,
        uri: &str,
        body: &str,
    ) -> (StatusCode, Vec<u8>, axum::http::HeaderMap) {
        let req = Request::builder()
            .method(method)
            .uri(uri)
            .body(Body::from(body.to_string()))
            .unwrap();
        let resp = app.router().oneshot(req).await.unwrap();
        let status = resp.status();
        let headers = resp.headers().clone();
        let bytes = resp
            .into_body()
            .collect()
            .await
            .unwrap()
            .to_bytes()
            .to_vec();
        (status, bytes, headers)
    }

    fn error_of(bytes: &[u8]) -> String {
        let v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
        v["error"].as_str().unwrap().to_string()
    }

    /// The OS error appears once in a printed error chain: in the message,
    /// not again as a `source()` (a chain printer prints both).
    #[test]
    fn serve_errors_say_the_os_error_once() {
        use std::error::Error as _;
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = taken.local_addr().unwrap();
        let os = std::net::TcpListener::bind(addr).unwrap_err().to_string();
        let (app, _) = app("bind");
        let e = app
            .serve(addr, |_| panic!("bound a port in use"))
            .unwrap_err();
        assert!(matches!(e, WebError::Bind { .. }), "{e:?}");
        assert_eq!(e.to_string(), format!("cannot listen on {addr}: {os}"));
        assert_eq!(e.to_string().matches(&os).count(), 1, "{e}");
        assert!(e.source().is_none(), "{:?}", e.source());

        let os = std::io::Error::from(std::io::ErrorKind::ConnectionReset);
        let os_text = os.to_string();
        let e = WebError::from(os);
        assert_eq!(e.to_string(), format!("server failed: {os_text}"));
        assert!(e.source().is_none(), "{:?}", e.source());
    }

    #[tokio::test]
    async fn pages_and_assets_are_served_from_the_binary() {
        let (app, _) = app("assets");
        let (s, body, _) = call(&app, "GET", "/", "").await;
        assert_eq!(s, StatusCode::OK);
        assert!(String::from_utf8(body).unwrap().contains("/assets/live.js"));
        let (s, body, _) = call(&app, "GET", "/calibrate", "").await;
        assert_eq!(s, StatusCode::OK);
        assert!(
            String::from_utf8(body)
                .unwrap()
                .contains("/assets/calibrate.js")
        );
        for (name, _, _) in assets::FILES {
            let (s, body, h) = call(&app, "GET", &format!("/assets/{name}"), "").await;
            assert_eq!(s, StatusCode::OK, "{name}");
            assert!(!body.is_empty(), "{name} is empty");
            assert!(
                h[header::CONTENT_TYPE]
                    .to_str()
                    .unwrap()
                    .starts_with("text/")
            );
        }
        let (s, body, _) = call(&app, "GET", "/assets/nope.js", "").await;
        assert_eq!(s, StatusCode::NOT_FOUND);
        assert!(error_of(&body).contains("nope.js"));
        // Nothing is fetched from elsewhere.
        for (_, _, text) in assets::FILES {
            assert!(!text.contains("https://") && !text.contains("http://"));
        }
        assert!(!assets::INDEX_HTML.contains("http") && !assets::CALIBRATE_HTML.contains("http"));
    }

    #[tokio::test]
    async fn bad_input_gets_clear_errors() {
        let (app, path) = app("bad");
        let cases = [
            (
                "POST",
                "/api/calibration/click",
                "{not json",
                "bad JSON body",
            ),
            (
                "POST",
                "/api/calibration/click",
                r#"{"colour":"mauve","x":1,"y":1}"#,
                "unknown colour",
            ),
            (
                "POST",
                "/api/calibration/click",
                r#"{"colour":"red","x":100,"y":1}"#,
                "off the 20x10 image",
            ),
            (
                "POST",
                "/api/calibration/click",
                r#"{"colour":"blue","x":3,"y":3}"#,
                "not on blue",
            ),
            (
                "PUT",
                "/api/calibration/colours/red",
                r#"{"min":[0,0,0],"max":[10,999,255]}"#,
                "S and V 0..255",
            ),
            (
                "PUT",
                "/api/calibration/colours/red",
                r#"{"min":[0,-1,0],"max":[10,9,255]}"#,
                "bad JSON body",
            ),
            (
                "PUT",
                "/api/calibration/plate",
                r#"{"heading_offset_deg":1000}"#,
                "between -180 and 180",
            ),
            (
                "PUT",
                "/api/calibration/corners",
                r#"{"corners_px":[[0,0],[1,0]]}"#,
                "bad JSON body",
            ),
            (
                "PUT",
                "/api/calibration/corners",
                r#"{"corners_px":[[0,0],[19,0],[19,9],[0,99]]}"#,
                "off the 20x10 image",
            ),
            (
                "POST",
                "/api/control",
                r#"{"cmd":"pause"}"#,
                "no match source",
            ),
            (
                "POST",
                "/api/control",
                r#"{"cmd":"speed","value":1e9}"#,
                "out of range",
            ),
        ];
        for (method, uri, body, want) in cases {
            let (s, bytes, _) = call(&app, method, uri, body).await;
            assert!(s.is_client_error(), "{uri} {body}: {s}");
            let e = error_of(&bytes);
            assert!(e.contains(want), "{uri} {body}: {e:?} lacks {want:?}");
        }
        let (s, _, _) = call(&app, "GET", "/api/calibration/mask.png?colour=teal", "").await;
        assert_eq!(s, StatusCode::BAD_REQUEST);
        assert!(!path.exists(), "a bad request wrote the file");
    }

    #[tokio::test]
    async fn click_mask_and_save_through_the_api() {
        let (app, path) = app("flow");
        let (s, _, h) = call(&app, "GET", "/api/calibration/mask.png?colour=yellow", "").await;
        assert_eq!(s, StatusCode::OK);
        assert_eq!(h["x-mask-pixels"], "100");
        let (s, body, _) = call(
            &app,
            "POST",
            "/api/calibration/click",
            r#"{"colour":"yellow","x":4.6,"y":5.2}"#,
        )
        .await;
        assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
        let v: serde_json::Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(v["click"]["pixels"], 9);
        assert_eq!(v["calibration"]["dirty"], true);
        let (s, _, _) = call(
            &app,
            "PUT",
            "/api/calibration/colours/yellow",
            r#"{"min":[24,250,0],"max":[36,255,255]}"#,
        )
        .await;
        assert_eq!(s, StatusCode::OK);
        let (_, _, h) = call(&app, "GET", "/api/calibration/mask.png?colour=yellow", "").await;
        assert_eq!(h["x-mask-pixels"], "0");
        let (s, body, _) = call(&app, "POST", "/api/calibration/save", "").await;
        assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
        let saved = Calibration::load(&path).unwrap();
        assert_eq!(saved.colour(vision::ColourName::Yellow).min, [24, 250, 0]);
        let (s, body, _) = call(&app, "GET", "/api/calibration/frame.png", "").await;
        assert_eq!(s, StatusCode::OK);
        assert_eq!(image::load_from_memory(&body).unwrap().width(), 20);
        let (s, body, _) = call(&app, "GET", "/api/calibration/detections", "").await;
        assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&body));
        let (s, _, _) = call(&app, "POST", "/api/calibration/use-live-frame", "").await;
        assert_eq!(s, StatusCode::CONFLICT);
        let (s, _, _) = call(&app, "GET", "/api/tick", "").await;
        assert_eq!(s, StatusCode::NOT_FOUND);
    }
}
