pub mod inspect;
pub mod motion_arg;
pub mod pose;
