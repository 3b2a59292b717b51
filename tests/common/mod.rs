//! Running the built `mwm-pipe` on a folder of its own (`<root>/data`, `<root>/reports`): what the
//! integration tests that drive the binary share (`mod binary;`).

use std::path::Path;
use std::process::{Command, Output};

/// `mwm-pipe --data <root>/data --reports <root>/reports <args…>`, not yet run.
pub fn cmd(root: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mwm-pipe"));
    c.arg("--data")
        .arg(root.join("data"))
        .arg("--reports")
        .arg(root.join("reports"))
        .args(args);
    c
}

/// [`cmd`] run to its end.
pub fn mwm(root: &Path, args: &[&str]) -> Output {
    cmd(root, args).output().expect("run mwm-pipe")
}

/// Its stdout then stderr, for assertion messages and searches.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Copies the folder `from` to `to`, recursively (a pristine store to damage).
#[allow(
    dead_code,
    reason = "each test crate compiles this module; not all copy stores"
)]
pub fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let dest = to.join(e.file_name());
        if e.path().is_dir() {
            copy_tree(&e.path(), &dest);
        } else {
            std::fs::copy(e.path(), dest).unwrap();
        }
    }
}
