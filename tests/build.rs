include!("../build-support/mujoco_link.rs");

fn main() {
    link_mujoco();
}
