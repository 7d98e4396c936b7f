//! Exports of a fitted avatar into the formats splatting and 3D tools already read.
