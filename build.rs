//! Records the git revision for output metadata and, with the `tch` feature, gives every binary a
//! RUNPATH to libtorch's lib folder, so `mwm-pipe` runs without LD_LIBRARY_PATH. The default build
//! links no libtorch and needs no RUNPATH.
fn main() {
    if std::env::var_os("CARGO_FEATURE_TCH").is_some() {
        println!("cargo:rerun-if-env-changed=LIBTORCH");
        if let Ok(dir) = std::env::var("LIBTORCH") {
            println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}/lib");
        }
    }
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/refs/heads");
    let rev = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=MWM_GIT_REV={rev}");
}
