//! What a size taken from the user or from a file may allocate.
//!
//! A frame count on the command line (`--frames 2000000000`), a length in seconds times a
//! rate, or a count in a file's header becomes a buffer of `count x 3V` floats. Such a size is
//! checked here before the buffer is made: the bytes it needs, computed with checked
//! arithmetic, against what this machine can hold. On Linux that is `MemAvailable + SwapFree`
//! from `/proc/meminfo` (read each time: it changes); elsewhere, or when that file cannot be
//! read, it is [`UNKNOWN_LIMIT`]. A refused size is an error that says what was asked, how
//! many bytes it needs and what the limit is, where the allocation would abort the process.

/// The limit where the available memory cannot be read: 64 GiB.
pub const UNKNOWN_LIMIT: u64 = 64 << 30;

/// The bytes an allocation may take now, and where that figure comes from.
#[must_use]
pub fn limit() -> (u64, &'static str) {
    match available() {
        Some(bytes) => (bytes, "available memory and swap"),
        None => (
            UNKNOWN_LIMIT,
            "facegen's limit where available memory is unknown",
        ),
    }
}

/// The process's peak resident memory so far in bytes (`VmHWM` of `/proc/self/status`), where
/// the system says (Linux); `None` elsewhere.
#[must_use]
pub fn peak_resident() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    kib_field(&text, "VmHWM:")
}

/// A `Name:   1234 kB` field of a `/proc` file, in bytes.
fn kib_field(text: &str, name: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(name))?;
    let kib: u64 = line[name.len()..]
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    kib.checked_mul(1024)
}

/// `MemAvailable + SwapFree` in bytes, where `/proc/meminfo` says.
fn available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let field = |name: &str| kib_field(&text, name);
    let memory = field("MemAvailable:")?;
    Some(memory.saturating_add(field("SwapFree:").unwrap_or(0)))
}

/// Checks that `counts` items (their product) of `item_bytes` bytes each can be held; returns
/// the number of items. `what` says what is asked, for the message (`"2000000000 frames of
/// 2117 vertices (frames x 3 x vertices floats)"`).
pub fn check(what: &str, counts: &[usize], item_bytes: usize) -> Result<usize, String> {
    let items = counts.iter().try_fold(1_usize, |a, &b| a.checked_mul(b));
    let bytes = items.and_then(|n| n.checked_mul(item_bytes));
    check_bytes(what, bytes)?;
    Ok(items.unwrap_or(0))
}

/// Checks that `bytes` (`None`: more than a `usize` holds) can be held.
pub fn check_bytes(what: &str, bytes: Option<usize>) -> Result<(), String> {
    let (limit, source) = limit();
    match bytes.map(|b| b as u64) {
        Some(b) if b <= limit => Ok(()),
        Some(b) => Err(format!(
            "{what} need {} of memory, more than the {} of {source}",
            human(b),
            human(limit)
        )),
        None => Err(format!(
            "{what} need more bytes than this machine can address (the {} of {source} is the limit)",
            human(limit)
        )),
    }
}

/// Bytes for people: `1.5 GiB`, `48.0 GiB`, `512 bytes`.
fn human(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["KiB", "MiB", "GiB", "TiB", "PiB"];
    if bytes < 1024 {
        return format!("{bytes} bytes");
    }
    let mut value = bytes as f64 / 1024.0;
    let mut unit = 0;
    while value >= 1024.0 && unit + 1 < UNITS.len() {
        value /= 1024.0;
        unit += 1;
    }
    format!("{value:.1} {}", UNITS[unit])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_within_the_limit_pass_and_others_name_what_and_the_limit() {
        assert_eq!(check("3 frames", &[3, 3, 4], 4), Ok(36));
        let (limit, _) = limit();
        assert!(limit > 1 << 20, "the machine seems to have {limit} bytes");
        let e = check(
            "2000000000 frames of 2117 vertices",
            &[2_000_000_000, 3, 2117],
            4,
        )
        .unwrap_err();
        assert!(
            e.contains("2000000000 frames of 2117 vertices need 46.2 TiB of memory")
                && e.contains("more than the"),
            "{e}"
        );
        let e = check("many", &[usize::MAX, 3], 4).unwrap_err();
        assert!(
            e.contains("more bytes than this machine can address"),
            "{e}"
        );
        assert_eq!(human(1536), "1.5 KiB");
        assert_eq!(human(100), "100 bytes");
    }
}
