//! What the two guards (tests/version_guard.rs: table values per kind version,
//! tests/figure_guard.rs: PNG digests per figure version) share: a silent observer for their tiny
//! runs and the CPU features their exact pins hold on.

use mwm_pipe::pipeline::exec::{Observer, Outcome};
use mwm_pipe::progress::{Progress, Silent};

pub struct Quiet;

impl Observer for Quiet {
    fn started(&self, _id: &str) -> Box<dyn Progress + Send> {
        Box::new(Silent)
    }
    fn finished(&self, _id: &str, _outcome: &Outcome) {}
}

/// The CPU features that select libm variants (glibc picks them by CPU feature, and they may differ
/// in a last bit): pins are exact only on machines with the features they were made with.
pub fn features() -> String {
    #[cfg(target_arch = "x86_64")]
    {
        let mut f = vec!["x86_64"];
        if std::arch::is_x86_feature_detected!("avx2") {
            f.push("avx2");
        }
        if std::arch::is_x86_feature_detected!("fma") {
            f.push("fma");
        }
        f.join("+")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::env::consts::ARCH.to_string()
    }
}

/// With `MWM_PIPE_UPDATE_PINS` set, writes `got` as the pins (under `section`, with this machine's
/// CPU features) and returns `None`. Otherwise returns the pinned `section` and whether the pins
/// were made with this machine's CPU features (so that exact hashes apply).
pub fn pins(
    path: &std::path::Path,
    section: &str,
    got: &impl serde::Serialize,
) -> Option<(serde_json::Value, bool)> {
    if std::env::var_os("MWM_PIPE_UPDATE_PINS").is_some() {
        let pins = serde_json::json!({"cpu_features": features(), section: got});
        std::fs::write(path, serde_json::to_string_pretty(&pins).unwrap() + "\n").unwrap();
        return None;
    }
    let pins: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let exact = pins["cpu_features"] == features();
    Some((pins[section].clone(), exact))
}
