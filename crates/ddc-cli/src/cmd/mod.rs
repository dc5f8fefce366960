pub mod bench;
pub mod compare;
pub mod inspect;
pub mod motion_arg;
pub mod pose;
pub mod synth;
