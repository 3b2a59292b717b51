//! What this machine is, as measurements name it: the CPU model, the logical cores this process
//! may use and the SIMD features the trainer's kernels choose by. Benchmarks print it and the
//! calibration cache is keyed by it, because one model name hides hosts of different speeds.

/// The CPU model (`model name` in /proc/cpuinfo, else "unknown CPU") and the logical cores this
/// process may use, e.g. "Intel(R) Xeon(R) Processor @ 2.00GHz, 2 logical cores". Never fails.
pub fn cpu_description() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| cpu_model(&text))
        .unwrap_or_else(|| "unknown CPU".to_string());
    match std::thread::available_parallelism() {
        Ok(n) if n.get() == 1 => format!("{model}, 1 logical core"),
        Ok(n) => format!("{model}, {n} logical cores"),
        Err(_) => model,
    }
}

/// The SIMD features the kernels choose by (`avx2 fma`, `avx2`, … or `no avx2`): what makes two
/// hosts of one model name run the trainer at different speeds.
pub fn cpu_features() -> String {
    #[cfg(target_arch = "x86_64")]
    {
        let found: Vec<&str> = [
            ("avx2", std::is_x86_feature_detected!("avx2")),
            ("fma", std::is_x86_feature_detected!("fma")),
            ("avx512f", std::is_x86_feature_detected!("avx512f")),
        ]
        .into_iter()
        .filter_map(|(name, has)| has.then_some(name))
        .collect();
        if found.is_empty() {
            "no avx2".to_string()
        } else {
            found.join(" ")
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::env::consts::ARCH.to_string()
    }
}

/// The first non-empty `model name` of a /proc/cpuinfo text, inner runs of spaces collapsed.
fn cpu_model(cpuinfo: &str) -> Option<String> {
    cpuinfo.lines().find_map(|line| {
        let (key, value) = line.split_once(':')?;
        let value = value.split_whitespace().collect::<Vec<_>>().join(" ");
        (key.trim() == "model name" && !value.is_empty()).then_some(value)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cpu_is_described_without_failing() {
        let cpu = cpu_description();
        assert!(!cpu.trim().is_empty());
        let text = "processor\t: 0\nvendor_id\t: GenuineIntel\nmodel name\t: Intel(R) Xeon(R)  Processor @ 2.00GHz\n";
        assert_eq!(
            cpu_model(text).as_deref(),
            Some("Intel(R) Xeon(R) Processor @ 2.00GHz")
        );
        assert_eq!(cpu_model("processor\t: 0\nmodel name\t:\n"), None);
        assert_eq!(cpu_model(""), None);
    }
}
