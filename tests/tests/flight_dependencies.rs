//! The flight code's bits depend on the exact versions of the crates it is built from (libm's
//! functions, nalgebra's quaternion product, postcard's encoding). The host workspace, the
//! firmware and the fuzz targets each have their own lockfile: this checks that every crate the
//! firmware and the fuzzer build fc-core from is the host's, at the same version, so the host's
//! digests are the firmware's by construction and not by luck.

use std::collections::{BTreeMap, BTreeSet};

/// A lockfile's packages: (name, version) -> dependencies as written ("name" or "name version").
type Packages = BTreeMap<(String, String), Vec<String>>;

fn packages(path: &str) -> Packages {
    let text = std::fs::read_to_string(tests::root().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"));
    let lock: toml::Table = toml::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    let field = |p: &toml::Table, key: &str| p.get(key).and_then(|v| v.as_str()).unwrap_or_default().to_owned();
    lock.get("package")
        .and_then(|p| p.as_array())
        .unwrap_or_else(|| panic!("{path}: no [[package]]"))
        .iter()
        .filter_map(|p| p.as_table())
        .map(|p| {
            let deps = p.get("dependencies").and_then(|d| d.as_array()).into_iter().flatten();
            ((field(p, "name"), field(p, "version")), deps.filter_map(|d| d.as_str().map(str::to_owned)).collect())
        })
        .collect()
}

/// Every (name, version) reachable from fc-core.
fn closure(path: &str) -> BTreeSet<(String, String)> {
    let all = packages(path);
    let resolve = |dep: &str| -> (String, String) {
        let mut words = dep.split(' ');
        let name = words.next().unwrap_or_default();
        let version = words.next();
        let found: Vec<_> = all.keys().filter(|(n, v)| n == name && version.is_none_or(|w| w == v)).collect();
        assert_eq!(found.len(), 1, "{path}: dependency {dep:?} resolves to {found:?}");
        found[0].clone()
    };
    let mut seen = BTreeSet::new();
    let mut todo = vec![resolve("fc-core")];
    while let Some(p) = todo.pop() {
        if seen.insert(p.clone()) {
            todo.extend(all[&p].iter().map(|d| resolve(d)));
        }
    }
    seen
}

#[test]
fn fc_core_resolves_to_the_same_crates_on_the_host_the_firmware_and_the_fuzzer() {
    // The host's tree is the larger (its features and dev-dependencies add crates); every crate
    // the firmware or the fuzzer builds fc-core from must be in it at the same version.
    let host = closure("Cargo.lock");
    for other in ["fc-core/firmware/Cargo.lock", "fc-core/fuzz/Cargo.lock"] {
        let differ: Vec<_> = closure(other).difference(&host).cloned().collect();
        assert!(differ.is_empty(), "{other} builds fc-core from {differ:?}, which Cargo.lock does not");
    }
    // The crates whose versions decide the bits are among them.
    for name in ["libm", "nalgebra", "postcard", "crc", "cobs", "heapless"] {
        assert!(host.iter().any(|(n, _)| n == name), "fc-core no longer depends on {name}: update this test");
    }
}
