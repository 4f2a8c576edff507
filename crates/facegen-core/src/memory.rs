//! What a size taken from the user or from a file may allocate.
//!
//! A frame count on the command line (`--frames 2000000000`), a length in seconds times a
//! rate, or a count in a file's header becomes a buffer of `count x 3V` floats. Such a size is
//! checked here before the buffer is made: the bytes it needs, computed with checked
//! arithmetic, against what this machine can hold. On Linux that is `MemAvailable + SwapFree`
//! from `/proc/meminfo` (read each time: it changes), or the process's control group's
//! memory limit where that is less; elsewhere, or when that file cannot be read, it is
//! [`UNKNOWN_LIMIT`]. A refused size is an error that says what was asked, how
//! many bytes it needs and what the limit is, where the allocation would abort the process.

/// The limit where the available memory cannot be read: 64 GiB.
pub const UNKNOWN_LIMIT: u64 = 64 << 30;

/// The bytes an allocation may take now, and where that figure comes from.
#[must_use]
pub fn limit() -> (u64, &'static str) {
    match available() {
        Some(bytes) => (
            bytes,
            "available memory and swap (or the control group's limit)",
        ),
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

/// `MemAvailable + SwapFree` in bytes, where `/proc/meminfo` says, and no more than the
/// memory limit of the process's control group, where it has one (a container or a batch
/// job's allocation: the machine's free memory is not what such a process may use).
fn available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let field = |name: &str| kib_field(&text, name);
    let memory = field("MemAvailable:")?;
    let machine = memory.saturating_add(field("SwapFree:").unwrap_or(0));
    let cgroup = std::fs::read_to_string("/proc/self/cgroup")
        .ok()
        .and_then(|c| cgroup_limit(&c, &|path| std::fs::read_to_string(path).ok()));
    Some(cgroup.map_or(machine, |c| c.min(machine)))
}

/// The memory limit of the control group that `/proc/self/cgroup` (`text`) names, read through
/// `read`: `memory.max` under cgroup v2 (`0::/path`), `memory.limit_in_bytes` under v1
/// (`N:memory:/path`), at the group's path or, inside a container that sees only its own
/// group, at the root. `None` where there is no limit ("max", or v1's near-2⁶³).
fn cgroup_limit(text: &str, read: &dyn Fn(&str) -> Option<String>) -> Option<u64> {
    let mut files = Vec::new();
    for line in text.lines() {
        let mut parts = line.splitn(3, ':');
        let (Some(_), Some(controllers), Some(path)) = (parts.next(), parts.next(), parts.next())
        else {
            continue;
        };
        let path = path.trim_end_matches('/');
        if controllers.is_empty() {
            files.push(format!("/sys/fs/cgroup{path}/memory.max"));
            files.push("/sys/fs/cgroup/memory.max".to_owned());
        } else if controllers.split(',').any(|c| c == "memory") {
            files.push(format!("/sys/fs/cgroup/memory{path}/memory.limit_in_bytes"));
            files.push("/sys/fs/cgroup/memory/memory.limit_in_bytes".to_owned());
        }
    }
    files
        .iter()
        .find_map(|f| read(f))
        .and_then(|v| v.trim().parse::<u64>().ok())
        .filter(|&v| v < 1 << 62)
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

    #[test]
    fn a_control_group_s_memory_limit_is_found_under_v1_and_v2() {
        let files = |pairs: &'static [(&'static str, &'static str)]| {
            move |path: &str| {
                pairs
                    .iter()
                    .find(|(p, _)| *p == path)
                    .map(|(_, v)| (*v).to_owned())
            }
        };
        let v2 = files(&[("/sys/fs/cgroup/job/7/memory.max", "1073741824\n")]);
        assert_eq!(cgroup_limit("0::/job/7\n", &v2), Some(1 << 30));
        let unlimited = files(&[("/sys/fs/cgroup/memory.max", "max\n")]);
        assert_eq!(cgroup_limit("0::/\n", &unlimited), None);
        let v1 = files(&[(
            "/sys/fs/cgroup/memory/docker/abc/memory.limit_in_bytes",
            "2147483648",
        )]);
        let text = "5:cpu,cpuacct:/docker/abc\n4:memory:/docker/abc\n0::/\n";
        assert_eq!(cgroup_limit(text, &v1), Some(2 << 30));
        let v1_unlimited = files(&[(
            "/sys/fs/cgroup/memory/memory.limit_in_bytes",
            "9223372036854771712",
        )]);
        assert_eq!(cgroup_limit("4:memory:/x\n", &v1_unlimited), None);
        assert_eq!(cgroup_limit("", &v1), None);
    }
}
