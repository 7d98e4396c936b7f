//! A small avatar on the built-in dog, served on a free loopback port.

use std::sync::Arc;

use smalpets_rig::avatar::Avatar;
use smalpets_rig::drive::surface_avatar;
use smalpets_smal::{BodyModel, BodyParams, quadruped};
use smalpets_viewer::payload;
use smalpets_viewer::server::{Entry, Server};

/// The built-in dog with the family's mean shape, as `n` surface Gaussians.
pub fn dog(n: usize) -> (&'static BodyModel, Avatar) {
    let m = quadruped::builtin();
    let mut p = BodyParams::zeros(m);
    let mean = &m.family("dog").unwrap().mean;
    p.betas[..mean.len()].copy_from_slice(mean);
    p.scale = 1.2;
    (m, surface_avatar(m, &p, n, 7).unwrap())
}

/// A server of one such avatar with the whole motion library.
pub fn serve(n: usize) -> (Server, Avatar) {
    let (m, avatar) = dog(n);
    let payload = payload::build(m, &avatar, &smalpets_rig::motion::library(), "dog").unwrap();
    let entry = Entry {
        name: "dog".into(),
        avatar: avatar.clone(),
        model: Arc::new(m.clone()),
        payload,
    };
    let server = Server::start(vec![entry], None, "127.0.0.1:0".parse().unwrap()).unwrap();
    (server, avatar)
}
