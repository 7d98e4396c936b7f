//! `smalpets serve` over HTTP: what it serves, the errors it gives to bad requests while
//! staying up, and a load test on loopback (run with `--nocapture` for its latencies).

mod common;
mod http;

use std::time::Instant;

use http::{get, raw};

#[test]
fn the_server_serves_the_page_the_payload_and_the_downloads() {
    let (server, avatar) = common::serve(400);
    let a = server.addr();

    let page = get(a, "/");
    assert_eq!(page.status, 200);
    assert!(
        page.header("content-type")
            .unwrap()
            .starts_with("text/html")
    );
    let html = String::from_utf8(page.body).unwrap();
    assert!(html.contains("smalpets viewer") && html.contains("SMALPETS_EMBEDDED = false"));

    let list: serde_json::Value = serde_json::from_slice(&get(a, "/api/avatars").body).unwrap();
    assert_eq!(list[0]["name"], "dog");
    assert_eq!(list[0]["gaussians"], 400);

    let p = get(a, "/api/avatars/0/payload");
    assert_eq!(p.status, 200);
    assert_eq!(&p.body[..4], b"SPV1");

    let ply = get(a, "/api/avatars/0/avatar.ply");
    assert_eq!(ply.status, 200);
    let g = smalpets_splat::read_ply_bytes(&ply.body, "download.ply".as_ref()).unwrap();
    assert_eq!(
        g.means, avatar.gaussians.means,
        "the PLY download is not the avatar"
    );

    let glb = get(a, "/api/avatars/0/avatar.glb?motion=sit");
    assert_eq!(glb.status, 200);
    assert_eq!(&glb.body[..4], b"glTF");

    let gif = get(a, "/api/avatars/0/motion.gif?motion=wag_tail&size=64");
    assert_eq!(gif.status, 200, "{}", String::from_utf8_lossy(&gif.body));
    assert_eq!(&gif.body[..3], b"GIF");
    let frames = image::codecs::gif::GifDecoder::new(std::io::Cursor::new(&gif.body)).unwrap();
    use image::AnimationDecoder;
    assert!(frames.into_frames().count() > 5, "the GIF does not move");
}

#[test]
fn bad_requests_get_http_errors_and_the_server_stays_up() {
    let (server, _) = common::serve(200);
    let a = server.addr();
    let cases: &[(&str, u16)] = &[
        ("/nothing/here", 404),
        ("/api/avatars/1/payload", 404),
        ("/api/avatars/-1/avatar.ply", 404),
        ("/api/avatars/zero/avatar.ply", 404),
        ("/../../../etc/passwd", 404),
        ("/api/avatars/0/../../../../etc/passwd", 404),
        ("/api/avatars/%2e%2e%2f%2e%2e%2fetc%2fpasswd/payload", 404),
        ("/api/avatars/0/motion.gif?motion=fly", 400),
        ("/api/avatars/0/motion.gif?motion=/etc/passwd", 400),
        ("/api/avatars/0/motion.gif?size=100000", 400),
        ("/api/avatars/0/motion.gif?size=-3", 400),
        ("/api/avatars/0/avatar.glb?motion=../walk.toml", 400),
        ("/api/avatars/0/avatar.glb?colour=red", 400),
    ];
    for (path, want) in cases {
        let r = get(a, path);
        assert_eq!(
            r.status,
            *want,
            "GET {path}: {}",
            String::from_utf8_lossy(&r.body)
        );
    }
    let post = raw(
        a,
        b"POST /api/avatars HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\nConnection: close\r\n\r\nhi",
    );
    assert_eq!(post.status, 405);
    // Not HTTP at all, a header with no end, a huge header: refused, never a crash.
    for garbage in [
        b"\x00\x01\x02 hello there\r\n\r\n".to_vec(),
        b"GET / HTTP/1.1\r\nHost: x\r\nBroken header line\r\n\r\n".to_vec(),
        [
            b"GET / HTTP/1.1\r\nX: ".to_vec(),
            vec![b'a'; 1 << 20],
            b"\r\n\r\n".to_vec(),
        ]
        .concat(),
    ] {
        let mut s = std::net::TcpStream::connect(a).unwrap();
        use std::io::{Read, Write};
        s.set_read_timeout(Some(std::time::Duration::from_secs(10)))
            .unwrap();
        let _ = s.write_all(&garbage);
        let mut buf = Vec::new();
        let _ = s.read_to_end(&mut buf);
        let head = String::from_utf8_lossy(&buf);
        assert!(
            buf.is_empty() || head.starts_with("HTTP/1.1 4"),
            "garbage got: {}",
            head.lines().next().unwrap_or("")
        );
    }
    assert_eq!(get(a, "/api/avatars").status, 200, "the server went down");
}

#[test]
fn a_few_hundred_concurrent_requests_all_succeed() {
    let (server, _) = common::serve(2000);
    let a = server.addr();
    let paths = [
        "/",
        "/api/avatars",
        "/api/avatars/0/payload",
        "/api/avatars/0/avatar.ply",
    ];
    let (clients, each) = (8, 40);
    let start = Instant::now();
    let mut lat: Vec<(usize, f64)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..clients)
            .map(|c| {
                s.spawn(move || {
                    (0..each)
                        .map(|i| {
                            let k = (c + i) % paths.len();
                            let t = Instant::now();
                            let r = get(a, paths[k]);
                            assert_eq!(r.status, 200, "GET {}", paths[k]);
                            assert!(!r.body.is_empty());
                            (k, t.elapsed().as_secs_f64() * 1e3)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let wall = start.elapsed().as_secs_f64();
    lat.sort_by(|x, y| x.1.total_cmp(&y.1));
    let pct = |p: f64| lat[((lat.len() - 1) as f64 * p) as usize].1;
    println!(
        "{} requests from {clients} clients in {wall:.2} s: latency p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        lat.len(),
        pct(0.5),
        pct(0.99),
        pct(1.0)
    );
    assert_eq!(lat.len(), clients * each);
}
