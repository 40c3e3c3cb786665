//! rosrust's message macro reads `ROSRUST_MSG_PATH` (set in the workspace's
//! `.cargo/config.toml`) at compile time; cargo does not know the macro reads
//! the .msg files, so tell it to rebuild when they change.
fn main() {
    println!("cargo:rerun-if-changed=msg");
    println!("cargo:rerun-if-env-changed=ROSRUST_MSG_PATH");
}
