//! The browser page at `/`: `web/app/` (the single-page app), `web/vendor/` (three.js and
//! three-vrm from npm, with their licences) and `clients/js/src/` (the JavaScript client the
//! page imports), compiled into the binary so that `serve` needs no other file or server.

use axum::http::{header, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;

/// One file of the page: the path it is served at, its media type and its bytes.
pub struct Asset {
    pub path: &'static str,
    pub content_type: &'static str,
    pub body: &'static [u8],
}

const JS: &str = "text/javascript; charset=utf-8";
const TEXT: &str = "text/plain; charset=utf-8";

/// `asset!(URL_PREFIX, DIR, FILE, TYPE)`: `DIR/FILE` of the repository served at `URL_PREFIX/FILE`.
macro_rules! asset {
    ($url:literal, $dir:literal, $file:literal, $type:expr) => {
        Asset {
            path: concat!($url, "/", $file),
            content_type: $type,
            body: include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/", $dir, "/", $file)),
        }
    };
}

/// Every file of the page (a test checks that none under its folders is missing).
pub static ASSETS: &[Asset] = &[
    Asset {
        path: "/",
        content_type: "text/html; charset=utf-8",
        body: include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/web/app/index.html")),
    },
    asset!("/app", "web/app", "index.html", "text/html; charset=utf-8"),
    asset!("/app", "web/app", "style.css", "text/css; charset=utf-8"),
    asset!("/app", "web/app", "main.js", JS),
    asset!("/app", "web/app", "scene.js", JS),
    asset!("/app", "web/app", "character.js", JS),
    asset!("/app", "web/app", "avatar.js", JS),
    asset!("/app", "web/app", "audio.js", JS),
    asset!("/app", "web/app", "pcm-worklet.js", JS),
    asset!("/app", "web/app", "timeline.js", JS),
    asset!("/app", "web/app", "settings.js", JS),
    asset!("/app", "web/app", "export.js", JS),
    asset!("/vendor", "web/vendor", "VERSIONS", TEXT),
    asset!("/vendor", "web/vendor", "three/LICENSE", TEXT),
    asset!("/vendor", "web/vendor", "three/build/three.core.js", JS),
    asset!("/vendor", "web/vendor", "three/build/three.module.js", JS),
    asset!(
        "/vendor",
        "web/vendor",
        "three/examples/jsm/controls/OrbitControls.js",
        JS
    ),
    asset!(
        "/vendor",
        "web/vendor",
        "three/examples/jsm/loaders/GLTFLoader.js",
        JS
    ),
    asset!(
        "/vendor",
        "web/vendor",
        "three/examples/jsm/exporters/GLTFExporter.js",
        JS
    ),
    asset!(
        "/vendor",
        "web/vendor",
        "three/examples/jsm/utils/BufferGeometryUtils.js",
        JS
    ),
    asset!(
        "/vendor",
        "web/vendor",
        "three/examples/jsm/utils/SkeletonUtils.js",
        JS
    ),
    asset!("/vendor", "web/vendor", "three-vrm/LICENSE", TEXT),
    asset!(
        "/vendor",
        "web/vendor",
        "three-vrm/lib/three-vrm.module.min.js",
        JS
    ),
    asset!("/clients/js/src", "clients/js/src", "index.js", JS),
    asset!("/clients/js/src", "clients/js/src", "stream.js", JS),
    asset!("/clients/js/src", "clients/js/src", "session.js", JS),
    asset!("/clients/js/src", "clients/js/src", "feed.js", JS),
    asset!("/clients/js/src", "clients/js/src", "bvh.js", JS),
    asset!("/clients/js/src", "clients/js/src", "transcript.js", JS),
    asset!("/clients/js/src", "clients/js/src", "wav.js", JS),
];

/// The page's routes, to merge into the HTTP router.
pub fn routes<S: Clone + Send + Sync + 'static>() -> Router<S> {
    Router::new()
        .route("/", get(serve))
        .route("/app/{*file}", get(serve))
        .route("/vendor/{*file}", get(serve))
        .route("/clients/js/src/{*file}", get(serve))
}

pub fn find(path: &str) -> Option<&'static Asset> {
    ASSETS.iter().find(|a| a.path == path)
}

async fn serve(uri: Uri) -> Response {
    match find(uri.path()) {
        Some(asset) => (
            [
                (header::CONTENT_TYPE, asset.content_type),
                // Revalidate each time: a new binary may carry a new page.
                (header::CACHE_CONTROL, "no-cache"),
                (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
            ],
            asset.body,
        )
            .into_response(),
        None => (
            StatusCode::NOT_FOUND,
            [(header::CONTENT_TYPE, TEXT)],
            format!("{} is not a file of the page\n", uri.path()),
        )
            .into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn files_under(dir: &Path, out: &mut Vec<String>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                files_under(&path, out);
            } else {
                out.push(path.to_string_lossy().into_owned());
            }
        }
    }

    #[test]
    fn every_file_of_the_page_is_served_with_its_type() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        for (dir, url) in [
            ("web/app", "/app"),
            ("web/vendor", "/vendor"),
            ("clients/js/src", "/clients/js/src"),
        ] {
            let mut files = Vec::new();
            files_under(&root.join(dir), &mut files);
            assert!(!files.is_empty(), "{dir} is empty");
            for file in files {
                let rel = file
                    .strip_prefix(&*root.join(dir).to_string_lossy())
                    .unwrap_or(&file)
                    .replace('\\', "/");
                let path = format!("{url}{rel}");
                assert!(find(&path).is_some(), "{path} is not in ASSETS");
            }
        }
        for a in ASSETS {
            let want = match a.path.rsplit('.').next() {
                Some("js") => JS,
                Some("css") => "text/css; charset=utf-8",
                Some("html") => "text/html; charset=utf-8",
                _ if a.path == "/" => "text/html; charset=utf-8",
                _ => TEXT,
            };
            assert_eq!(a.content_type, want, "{}", a.path);
            assert!(!a.body.is_empty(), "{} is empty", a.path);
        }
    }

    #[test]
    fn the_page_imports_only_what_is_served() {
        let Some(index) = find("/") else {
            panic!("no page at /")
        };
        let html = String::from_utf8_lossy(index.body);
        for needle in [
            "/vendor/three/build/three.module.js",
            "/vendor/three/examples/jsm/",
            "/vendor/three-vrm/lib/three-vrm.module.min.js",
            "/clients/js/src/index.js",
            "/app/main.js",
            "/app/style.css",
        ] {
            assert!(html.contains(needle), "index.html lacks {needle}");
            if !needle.ends_with('/') {
                assert!(find(needle).is_some(), "{needle} is not served");
            }
        }
        assert!(
            !html.contains("https://"),
            "the page loads nothing from elsewhere"
        );
    }
}
