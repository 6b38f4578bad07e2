//! `punos serve` over plain HTTP: the page's routes, saves with conflict detection, live
//! change events, and each refusal (traversal, foreign writes, size, foreign Host/Origin).
//! Requests are written by hand so that tests can send what a browser would never send.

use punos::serve::{Config, ServeError, Server};
use punos::shader::MAX_SOURCE_BYTES;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const SHADER: &str = "// the shader under test\nfn f() {}\n";
const SECRET: &str = "secret outside the bundle";
/// The library files the fixture's server is started with.
const LIBRARY: [(&str, &str); 2] = [("a.wgsl", "// library a\n"), ("b.wgsl", "// library b\n")];

struct Fixture {
    dir: PathBuf,
    server: Server,
}

impl Fixture {
    fn new(name: &str) -> Fixture {
        let dir = std::env::temp_dir().join(format!("punos-serve-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let bundle = dir.join("bundle");
        std::fs::create_dir_all(bundle.join("sub")).unwrap();
        std::fs::write(bundle.join("index.html"), "<!doctype html><title>t</title>").unwrap();
        std::fs::write(bundle.join("app.wasm"), b"\0asm\x01\0\0\0").unwrap();
        std::fs::write(bundle.join("big.wasm"), big_wasm()).unwrap();
        std::fs::write(bundle.join(".hidden"), "hidden").unwrap();
        std::fs::write(bundle.join("sub/inner.txt"), "inner").unwrap();
        std::fs::write(dir.join("secret.txt"), SECRET).unwrap();
        std::os::unix::fs::symlink(dir.join("secret.txt"), bundle.join("link.txt")).unwrap();
        std::fs::create_dir_all(dir.join("shaders")).unwrap();
        std::fs::write(dir.join("shaders/weave.wgsl"), SHADER).unwrap();
        std::fs::create_dir_all(dir.join("shaders/lib")).unwrap();
        let library: Vec<PathBuf> = LIBRARY
            .iter()
            .map(|(name, text)| {
                let path = dir.join("shaders/lib").join(name);
                std::fs::write(&path, text).unwrap();
                path
            })
            .collect();
        let server = Server::start(Config {
            bundle,
            shader: dir.join("shaders/weave.wgsl"),
            library,
            port: 0,
        })
        .expect("server starts");
        Fixture { dir, server }
    }

    fn shader_path(&self) -> PathBuf {
        self.dir.join("shaders/weave.wgsl")
    }

    fn host(&self) -> String {
        format!("127.0.0.1:{}", self.server.addr().port())
    }

    /// A request with this server's own Host and the given extra header lines.
    fn request(&self, method: &str, path: &str, headers: &[String], body: &[u8]) -> Reply {
        let mut all = vec![format!("Host: {}", self.host())];
        all.extend_from_slice(headers);
        raw(self.server.addr(), method, path, &all, body)
    }

    fn get(&self, path: &str) -> Reply {
        self.request("GET", path, &[], b"")
    }

    fn etag(&self) -> String {
        self.get("/shader")
            .header("etag")
            .expect("GET /shader has an ETag")
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

#[derive(Debug)]
struct Reply {
    status: u16,
    headers: Vec<(String, String)>,
    body: Vec<u8>,
}

impl Reply {
    fn header(&self, name: &str) -> Option<String> {
        self.headers
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.clone())
    }

    fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

fn raw(
    addr: std::net::SocketAddr,
    method: &str,
    path: &str,
    headers: &[String],
    body: &[u8],
) -> Reply {
    let mut stream = TcpStream::connect(addr).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut head = format!("{method} {path} HTTP/1.1\r\nConnection: close\r\n");
    for h in headers {
        head.push_str(h);
        head.push_str("\r\n");
    }
    head.push_str(&format!("Content-Length: {}\r\n\r\n", body.len()));
    stream.write_all(head.as_bytes()).unwrap();
    // The server may answer (413) before reading a large body; a reset then is fine.
    let _ = stream.write_all(body);
    let mut bytes = Vec::new();
    let _ = stream.read_to_end(&mut bytes);
    parse(&bytes)
}

fn parse(bytes: &[u8]) -> Reply {
    let split = bytes
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no HTTP head in {:?}", String::from_utf8_lossy(bytes)));
    let head = String::from_utf8_lossy(&bytes[..split]).into_owned();
    let mut lines = head.lines();
    let status = lines
        .next()
        .unwrap()
        .split(' ')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let headers = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_string(), v.trim().to_string()))
        .collect();
    Reply {
        status,
        headers,
        body: bytes[split + 4..].to_vec(),
    }
}

/// 256 KiB shaped like code: repetitive enough to compress, not a single repeated byte.
fn big_wasm() -> Vec<u8> {
    let mut bytes = b"\0asm\x01\0\0\0".to_vec();
    let mut x: u32 = 1;
    while bytes.len() < 256 * 1024 {
        x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        bytes.extend_from_slice(&[0x20, (x >> 28) as u8, 0x41, 0x0b]);
    }
    bytes
}

/// The body of a `Transfer-Encoding: chunked` reply, de-chunked.
fn dechunk(body: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut rest = body;
    loop {
        let line_end = rest
            .windows(2)
            .position(|w| w == b"\r\n")
            .expect("chunk size line");
        let size_text = std::str::from_utf8(&rest[..line_end]).unwrap();
        let size = usize::from_str_radix(size_text.split(';').next().unwrap().trim(), 16).unwrap();
        rest = &rest[line_end + 2..];
        if size == 0 {
            return out;
        }
        out.extend_from_slice(&rest[..size]);
        rest = &rest[size + 2..];
    }
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap()
}

#[test]
fn listens_on_loopback_only() {
    let f = Fixture::new("loopback");
    assert!(f.server.addr().ip().is_loopback());
    assert_eq!(f.server.url(), format!("http://{}/", f.host()));
}

#[test]
fn serves_the_bundle() {
    let f = Fixture::new("bundle");
    let index = f.get("/");
    assert_eq!(index.status, 200);
    assert!(index
        .header("content-type")
        .unwrap()
        .starts_with("text/html"));
    assert!(index.text().contains("<title>t</title>"));
    let wasm = f.get("/app.wasm");
    assert_eq!(wasm.status, 200);
    assert_eq!(wasm.header("content-type").unwrap(), "application/wasm");
    assert_eq!(wasm.body, b"\0asm\x01\0\0\0");
    assert_eq!(f.get("/missing.js").status, 404);
}

#[test]
fn compresses_by_accept_encoding() {
    let f = Fixture::new("compress");
    let original = big_wasm();
    let plain = f.get("/big.wasm");
    assert_eq!(plain.header("content-encoding"), None);
    assert_eq!(plain.body, original);
    for (accept, expect) in [
        ("gzip", "gzip"),
        ("br", "br"),
        ("gzip, deflate, br, zstd", "br"),
    ] {
        let reply = f.request(
            "GET",
            "/big.wasm",
            &[format!("Accept-Encoding: {accept}")],
            b"",
        );
        assert_eq!(reply.status, 200);
        assert_eq!(reply.header("content-type").unwrap(), "application/wasm");
        assert_eq!(
            reply.header("content-encoding").as_deref(),
            Some(expect),
            "{accept}"
        );
        assert!(reply
            .header("vary")
            .is_some_and(|v| v.to_ascii_lowercase().contains("accept-encoding")));
        let sent = if reply.header("transfer-encoding").as_deref() == Some("chunked") {
            dechunk(&reply.body)
        } else {
            reply.body.clone()
        };
        let mut decoded = Vec::new();
        if expect == "gzip" {
            flate2::read::GzDecoder::new(&sent[..])
                .read_to_end(&mut decoded)
                .unwrap();
        } else {
            brotli_decompressor::Decompressor::new(&sent[..], 4096)
                .read_to_end(&mut decoded)
                .unwrap();
        }
        assert_eq!(decoded, original, "{accept}: the bytes survive");
        assert!(
            sent.len() * 2 < original.len(),
            "{accept}: {} bytes sent for {}",
            sent.len(),
            original.len()
        );
    }
}

#[test]
fn serves_the_shader_with_an_etag() {
    let f = Fixture::new("get");
    let reply = f.get("/shader");
    assert_eq!(reply.status, 200);
    assert_eq!(reply.text(), SHADER);
    assert!(reply
        .header("content-type")
        .unwrap()
        .starts_with("text/plain"));
    assert!(reply
        .header("x-punos-file")
        .unwrap()
        .ends_with("weave.wgsl"));
    let tag = reply.header("etag").unwrap();
    let again = f.request("GET", "/shader", &[format!("If-None-Match: {tag}")], b"");
    assert_eq!(again.status, 304);
    std::fs::write(f.shader_path(), "// changed\n").unwrap();
    assert_ne!(f.etag(), tag, "a new text has a new ETag");
}

#[test]
fn saves_atomically_and_keeps_the_previous_version() {
    let f = Fixture::new("save");
    let tag = f.etag();
    let new_text = "// saved from the page\n";
    let reply = f.request(
        "PUT",
        "/shader",
        &[
            format!("If-Match: {tag}"),
            format!("Origin: http://{}", f.host()),
            "Content-Type: text/plain; charset=utf-8".into(),
        ],
        new_text.as_bytes(),
    );
    assert_eq!(reply.status, 200, "{}", reply.text());
    assert_eq!(read(&f.shader_path()), new_text);
    assert_eq!(read(&f.dir.join("shaders/weave.wgsl.bak")), SHADER);
    assert_eq!(reply.header("etag").unwrap(), f.etag());
    let leftovers: Vec<_> = std::fs::read_dir(f.dir.join("shaders"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("punos-save"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn refuses_a_save_made_against_an_older_version() {
    let f = Fixture::new("stale");
    let old = f.etag();
    std::fs::write(f.shader_path(), "// edited on disk meanwhile\n").unwrap();
    let reply = f.request(
        "PUT",
        "/shader",
        &[format!("If-Match: {old}")],
        b"// from the page",
    );
    assert_eq!(reply.status, 412);
    assert!(reply.text().contains("changed on disk"), "{}", reply.text());
    assert_eq!(read(&f.shader_path()), "// edited on disk meanwhile\n");
}

#[test]
fn refuses_a_save_without_if_match() {
    let f = Fixture::new("nomatch");
    let reply = f.request("PUT", "/shader", &[], b"// blind write");
    assert_eq!(reply.status, 428);
    assert_eq!(read(&f.shader_path()), SHADER);
}

#[test]
fn refuses_a_body_over_the_limit() {
    let f = Fixture::new("size");
    let tag = f.etag();
    let body = vec![b'/'; MAX_SOURCE_BYTES + 1];
    let reply = f.request("PUT", "/shader", &[format!("If-Match: {tag}")], &body);
    assert_eq!(reply.status, 413);
    assert_eq!(read(&f.shader_path()), SHADER);
    // Exactly at the limit is fine.
    let body = vec![b'/'; MAX_SOURCE_BYTES];
    let reply = f.request("PUT", "/shader", &[format!("If-Match: {tag}")], &body);
    assert_eq!(reply.status, 200, "{}", reply.text());
}

#[test]
fn refuses_a_body_that_is_not_utf8() {
    let f = Fixture::new("utf8");
    let tag = f.etag();
    let reply = f.request("PUT", "/shader", &[format!("If-Match: {tag}")], b"\xff\xfe");
    assert_eq!(reply.status, 400);
    assert_eq!(read(&f.shader_path()), SHADER);
}

#[test]
fn refuses_writes_to_anything_but_the_shader() {
    let f = Fixture::new("writes");
    let tag = f.etag();
    for (method, path) in [
        ("PUT", "/index.html"),
        ("POST", "/index.html"),
        ("DELETE", "/index.html"),
        ("PUT", "/new.txt"),
        ("PUT", "/../secret.txt"),
        ("POST", "/shader"),
        ("DELETE", "/shader"),
        ("PUT", "/events"),
        ("PUT", "/library/0"),
        ("POST", "/library/1"),
        ("PUT", "/library"),
    ] {
        let reply = f.request(method, path, &[format!("If-Match: {tag}")], b"overwritten");
        assert_eq!(reply.status, 405, "{method} {path}: {}", reply.text());
    }
    assert_eq!(
        read(&f.dir.join("bundle/index.html")),
        "<!doctype html><title>t</title>"
    );
    assert!(!f.dir.join("bundle/new.txt").exists());
    assert_eq!(read(&f.dir.join("secret.txt")), SECRET);
    assert_eq!(read(&f.shader_path()), SHADER);
    assert_eq!(read(&f.dir.join("shaders/lib/a.wgsl")), LIBRARY[0].1);
}

#[test]
fn serves_the_library_it_was_started_with_and_nothing_else() {
    let f = Fixture::new("library");
    let names = f.get("/library");
    assert_eq!(names.status, 200);
    let names = names.text();
    let names: Vec<&str> = names.lines().collect();
    assert_eq!(names.len(), 2, "{names:?}");
    assert!(names[0].ends_with("shaders/lib/a.wgsl"), "{names:?}");
    for (i, (_, text)) in LIBRARY.iter().enumerate() {
        let reply = f.get(&format!("/library/{i}"));
        assert_eq!(reply.status, 200, "{}", reply.text());
        assert_eq!(reply.text(), *text);
        assert!(reply
            .header("x-punos-file")
            .unwrap()
            .ends_with(LIBRARY[i].0));
    }
    // By number only: no index beyond the list, no names, no way out of it.
    for path in [
        "/library/2",
        "/library/-1",
        "/library/a.wgsl",
        "/library/..%2f..%2fsecret.txt",
        "/library/0/../../secret.txt",
    ] {
        let reply = f.get(path);
        assert!(
            [400, 404].contains(&reply.status),
            "{path}: {} {}",
            reply.status,
            reply.text()
        );
        assert!(!reply.text().contains(SECRET), "{path}");
    }
}

#[test]
fn refuses_path_traversal() {
    let f = Fixture::new("traversal");
    for path in [
        "/../secret.txt",
        "/%2e%2e/secret.txt",
        "/..%2fsecret.txt",
        "/sub/../../secret.txt",
        "/..%5csecret.txt",
        "/./index.html",
    ] {
        let reply = f.get(path);
        assert_eq!(reply.status, 400, "{path}: {}", reply.text());
        assert!(
            reply.text().contains("traversal"),
            "{path}: {}",
            reply.text()
        );
    }
    // Nothing outside the bundle's own plain files: no sub-folders, dot-files, symlinks.
    for path in [
        "/link.txt",
        "/.hidden",
        "/sub/inner.txt",
        "/sub",
        "/secret.txt",
    ] {
        let reply = f.get(path);
        assert_eq!(reply.status, 404, "{path}: {}", reply.text());
        assert!(!reply.text().contains(SECRET));
    }
}

#[test]
fn refuses_a_foreign_host() {
    let f = Fixture::new("host");
    let port = f.server.addr().port();
    for host in [
        format!("evil.example:{port}"),
        "127.0.0.1".to_string(),
        format!("127.0.0.1:{}", port.wrapping_add(1)),
    ] {
        for (method, path) in [("GET", "/shader"), ("GET", "/"), ("GET", "/events")] {
            let reply = raw(
                f.server.addr(),
                method,
                path,
                &[format!("Host: {host}")],
                b"",
            );
            assert_eq!(reply.status, 403, "{host} {path}");
            assert!(reply.text().contains("DNS rebinding"), "{}", reply.text());
            assert!(!reply.text().contains("the shader under test"));
        }
    }
    let tag = f.etag();
    let reply = raw(
        f.server.addr(),
        "PUT",
        "/shader",
        &[
            format!("Host: evil.example:{port}"),
            format!("If-Match: {tag}"),
        ],
        b"// rebound",
    );
    assert_eq!(reply.status, 403);
    assert_eq!(read(&f.shader_path()), SHADER);
    // `localhost` is this origin too.
    let ok = raw(
        f.server.addr(),
        "GET",
        "/shader",
        &[format!("Host: localhost:{port}")],
        b"",
    );
    assert_eq!(ok.status, 200);
}

#[test]
fn refuses_a_foreign_origin() {
    let f = Fixture::new("origin");
    let tag = f.etag();
    for origin in [
        "http://evil.example",
        "null",
        "https://127.0.0.1:1",
        "http://127.0.0.1",
    ] {
        let reply = f.request(
            "PUT",
            "/shader",
            &[format!("Origin: {origin}"), format!("If-Match: {tag}")],
            b"// cross-site",
        );
        assert_eq!(reply.status, 403, "{origin}");
        assert!(reply.text().contains("cross-origin"), "{}", reply.text());
        let reply = f.request("GET", "/shader", &[format!("Origin: {origin}")], b"");
        assert_eq!(reply.status, 403, "{origin}");
    }
    assert_eq!(read(&f.shader_path()), SHADER);
    let own = format!("http://localhost:{}", f.server.addr().port());
    assert_eq!(
        f.request("GET", "/shader", &[format!("Origin: {own}")], b"")
            .status,
        200
    );
}

/// The next SSE `event:`/`data:` pair, `None` when the deadline passes first.
fn next_event(reader: &mut BufReader<TcpStream>, deadline: Instant) -> Option<(String, String)> {
    let mut event = String::new();
    let mut data = String::new();
    while Instant::now() < deadline {
        let mut line = String::new();
        match reader.read_line(&mut line) {
            Ok(0) => return None,
            Ok(_) => {}
            Err(e)
                if e.kind() == std::io::ErrorKind::WouldBlock
                    || e.kind() == std::io::ErrorKind::TimedOut =>
            {
                continue
            }
            Err(e) => panic!("reading events: {e}"),
        }
        let line = line.trim_end();
        if let Some(v) = line.strip_prefix("event:") {
            event = v.trim().to_string();
        } else if let Some(v) = line.strip_prefix("data:") {
            data = v.trim().to_string();
        } else if line.is_empty() && !event.is_empty() {
            return Some((event, data));
        }
    }
    None
}

#[test]
fn pushes_an_event_when_the_file_changes_on_disk() {
    let f = Fixture::new("events");
    let mut stream = TcpStream::connect(f.server.addr()).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    write!(
        stream,
        // A browser offers compression; an event stream must still arrive event by event.
        "GET /events HTTP/1.1\r\nHost: {}\r\nAccept: text/event-stream\r\n\
         Accept-Encoding: gzip, deflate, br\r\n\r\n",
        f.host()
    )
    .unwrap();
    let mut reader = BufReader::new(stream);
    let mut status = String::new();
    reader.read_line(&mut status).unwrap();
    assert!(status.contains(" 200 "), "{status}");
    // The current versions come first: the shader's and the library's, in either order.
    let deadline = Instant::now() + Duration::from_secs(5);
    let mut first: Vec<(String, String)> = (0..2)
        .map(|_| next_event(&mut reader, deadline).expect("the current versions come first"))
        .collect();
    first.sort();
    assert_eq!(first[1], ("shader".to_string(), f.etag()));
    assert_eq!(first[0].0, "library");

    // A library file changed: a new library version.
    std::fs::write(f.dir.join("shaders/lib/b.wgsl"), "// library b, edited\n").unwrap();
    let next = next_event(&mut reader, Instant::now() + Duration::from_secs(5))
        .expect("a library event within 5 s");
    assert_eq!(next.0, "library");
    assert_ne!(next.1, first[0].1);

    // Saved the way editors do: a new file renamed over the old one. (The library's write
    // above truncated, then wrote: it may have been seen twice, so its events are skipped.)
    let temp = f.dir.join("shaders/.weave.wgsl.swp");
    std::fs::write(&temp, "// changed on disk\n").unwrap();
    std::fs::rename(&temp, f.shader_path()).unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    let next = std::iter::from_fn(|| next_event(&mut reader, deadline))
        .find(|(kind, _)| kind != "library")
        .expect("a change event within 5 s");
    assert_eq!(next, ("shader".to_string(), f.etag()));

    std::fs::remove_file(f.shader_path()).unwrap();
    let gone = next_event(&mut reader, Instant::now() + Duration::from_secs(5))
        .expect("an event when the file goes");
    assert_eq!(gone.0, "unavailable");
    assert_eq!(f.get("/shader").status, 404);
}

#[test]
fn refuses_to_start_without_a_bundle() {
    let dir = std::env::temp_dir().join(format!("punos-serve-nobundle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("s.wgsl"), SHADER).unwrap();
    std::fs::write(dir.join("index.html"), "").unwrap();
    let err = Server::start(Config {
        bundle: dir.join("nothing"),
        shader: dir.join("s.wgsl"),
        library: Vec::new(),
        port: 0,
    })
    .err()
    .expect("no bundle, no server");
    assert!(matches!(err, ServeError::NoBundle(_)));
    assert!(err.to_string().contains("cargo xtask web"), "{err}");
    let err = Server::start(Config {
        bundle: dir.clone(),
        shader: dir.join("missing.wgsl"),
        library: Vec::new(),
        port: 0,
    });
    let _ = std::fs::remove_dir_all(&dir);
    assert!(err.is_err());
}
