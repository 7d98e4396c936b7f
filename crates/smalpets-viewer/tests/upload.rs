//! `smalpets serve --allow-fit`: an uploaded asset is type-checked from its bytes, fitted
//! (one fit at a time) and joins the avatar list; bad uploads get HTTP errors, a name
//! cannot place the upload outside the fits folder, and a server without fitting refuses.

mod common;
mod http;

use std::sync::Arc;
use std::time::{Duration, Instant};

use http::{get, raw};
use smalpets_fit::options::FitOptions;
use smalpets_pipeline::mesh_out::{MeshFormat, write_mesh};
use smalpets_smal::{BodyParams, Lbs};
use smalpets_viewer::server::{FitSettings, MAX_UPLOAD, Server};

fn post(addr: std::net::SocketAddr, path: &str, body: &[u8]) -> http::Reply {
    let head = format!(
        "POST {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    raw(addr, &[head.as_bytes(), body].concat())
}

#[test]
fn an_uploaded_asset_is_fitted_and_joins_the_list() {
    let dir = tempfile::tempdir().unwrap();
    let (m, _) = common::dog(1);
    let mut p = BodyParams::zeros(m);
    let mean = &m.family("dog").unwrap().mean;
    p.betas[..mean.len()].copy_from_slice(mean);
    let verts = Lbs::new().forward(m, &p).unwrap().verts.clone();
    let glb = dir.path().join("dog.glb");
    write_mesh(&glb, MeshFormat::Glb, &verts, &m.faces).unwrap();
    let fits = dir.path().join("fits");
    let settings = FitSettings {
        model: Arc::new(m.clone()),
        options: FitOptions::smoke(),
        family: "dog".into(),
        dir: fits.clone(),
        model_source: "built-in".into(),
    };
    let server = Server::start(Vec::new(), Some(settings), "127.0.0.1:0".parse().unwrap()).unwrap();
    let a = server.addr();
    assert_eq!(get(a, "/api/avatars").body, b"[]");
    let config = get(a, "/api/config");
    assert_eq!(config.header("content-type"), Some("application/json"));
    let config: serde_json::Value = serde_json::from_slice(&config.body).unwrap();
    assert_eq!(config["allow_fit"], true);

    // Not a photo nor an asset, whatever its name says; too large.
    let r = post(a, "/api/fits?name=dog.glb", b"#!/bin/sh\nrm -rf /\n");
    assert_eq!(r.status, 415, "{}", String::from_utf8_lossy(&r.body));
    // Said to be one byte past the limit: refused from its length, before it is read.
    let head = format!(
        "POST /api/fits?name=big.png HTTP/1.1\r\nHost: {a}\r\nContent-Length: {}\r\nConnection: close\r\n\r\nPNG",
        MAX_UPLOAD + 1
    );
    assert_eq!(raw(a, head.as_bytes()).status, 413);
    assert_eq!(post(a, "/api/fits?colour=red", b"x").status, 400);

    // A real asset, under a name that tries to leave the folder.
    let bytes = std::fs::read(&glb).unwrap();
    let r = post(a, "/api/fits?name=..%2F..%2Fescape%2Fmy%20dog!.glb", &bytes);
    assert_eq!(r.status, 202, "{}", String::from_utf8_lossy(&r.body));
    let job: serde_json::Value = serde_json::from_slice(&r.body).unwrap();
    assert_eq!(job["job"], 0);
    assert_eq!(
        post(a, "/api/fits?name=again.glb", &bytes).status,
        409,
        "two fits at once"
    );
    let start = Instant::now();
    let done = loop {
        let j: serde_json::Value = serde_json::from_slice(&get(a, "/api/fits/0").body).unwrap();
        match j["state"].as_str().unwrap() {
            "running" => {}
            "done" => break j,
            other => panic!("the fit ended {other}: {}", j["message"]),
        }
        assert!(
            start.elapsed() < Duration::from_secs(600),
            "the fit never ended"
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    assert_eq!(done["avatar"], 0);
    let list: serde_json::Value = serde_json::from_slice(&get(a, "/api/avatars").body).unwrap();
    assert_eq!(list[0]["name"], "000-mydog");
    let payload = get(a, "/api/avatars/0/payload");
    assert_eq!((payload.status, &payload.body[..4]), (200, &b"SPV1"[..]));
    // Everything stayed in the fits folder.
    assert!(fits.join("uploads/000-mydog.glb").exists());
    assert!(fits.join("000-mydog/avatar.safetensors").exists());
    assert!(!dir.path().join("escape").exists());
    assert_eq!(get(a, "/api/fits/7").status, 404);
}

#[test]
fn a_server_without_fitting_refuses_uploads() {
    let (server, _) = common::serve(100);
    let a = server.addr();
    assert_eq!(
        post(a, "/api/fits?name=dog.png", b"\x89PNG\r\n\x1a\n").status,
        403
    );
    assert_eq!(get(a, "/api/fits/0").status, 404);
    let config: serde_json::Value = serde_json::from_slice(&get(a, "/api/config").body).unwrap();
    assert_eq!(config["allow_fit"], false);
}
