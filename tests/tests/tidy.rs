//! Tidy checks: the invariants of `ARCHITECTURE.md` that a reviewer would otherwise have to
//! remember. Dependency direction between our crates, package metadata, and file headers.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ lives inside the workspace")
        .to_path_buf()
}

/// Our library crates and the internal crates each may depend on (DESIGN.md §2).
fn allowed_internal_deps() -> BTreeMap<&'static str, BTreeSet<&'static str>> {
    let mut m = BTreeMap::new();
    m.insert("sph-kernels", BTreeSet::new());
    m.insert("sph-grid", BTreeSet::new());
    m.insert("wall-sdf", BTreeSet::new());
    m.insert("wall-weights", BTreeSet::from(["sph-kernels"]));
    m.insert(
        "sph-solver",
        BTreeSet::from(["sph-kernels", "sph-grid", "wall-sdf", "wall-weights"]),
    );
    m.insert("sph-io", BTreeSet::new());
    m
}

fn read_toml(path: &Path) -> toml::Table {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.parse::<toml::Table>()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every dependency table of a manifest: normal, dev, build and target-specific ones.
fn dependency_names(manifest: &toml::Table) -> BTreeSet<String> {
    let mut names = BTreeSet::new();
    let mut collect = |t: &toml::Table| {
        for key in ["dependencies", "dev-dependencies", "build-dependencies"] {
            if let Some(deps) = t.get(key).and_then(|d| d.as_table()) {
                names.extend(deps.keys().cloned());
            }
        }
    };
    collect(manifest);
    if let Some(targets) = manifest.get("target").and_then(|t| t.as_table()) {
        for target in targets.values().filter_map(|t| t.as_table()) {
            collect(target);
        }
    }
    names
}

#[test]
fn internal_dependencies_follow_the_crate_map() {
    let root = workspace_root();
    let allowed = allowed_internal_deps();
    let internal: BTreeSet<&str> = allowed.keys().copied().collect();
    for (krate, may_use) in &allowed {
        let manifest = read_toml(&root.join("crates").join(krate).join("Cargo.toml"));
        for dep in dependency_names(&manifest) {
            if internal.contains(dep.as_str()) {
                assert!(
                    may_use.contains(dep.as_str()),
                    "{krate} depends on {dep}, which DESIGN.md §2 / ARCHITECTURE.md forbid \
                     (allowed: {may_use:?})"
                );
            }
        }
    }
}

#[test]
fn every_library_crate_is_in_the_crate_map() {
    let root = workspace_root();
    let allowed = allowed_internal_deps();
    for entry in fs::read_dir(root.join("crates")).expect("crates/ exists") {
        let name = entry.expect("readable dir entry").file_name();
        let name = name.to_string_lossy();
        assert!(
            allowed.contains_key(name.as_ref()),
            "crates/{name} is not in the crate map of ARCHITECTURE.md and this test"
        );
    }
}

#[test]
fn library_crates_carry_publishable_metadata() {
    let root = workspace_root();
    for krate in allowed_internal_deps().keys() {
        let dir = root.join("crates").join(krate);
        let manifest = read_toml(&dir.join("Cargo.toml"));
        let package = manifest["package"].as_table().expect("[package]");
        assert!(
            package.get("version").and_then(|v| v.as_str()).is_some(),
            "{krate}: each crate owns its version (no version.workspace)"
        );
        for key in ["description", "license", "readme"] {
            assert!(
                package.contains_key(key),
                "{krate}: [package] lacks `{key}`"
            );
        }
        assert!(
            dir.join("README.md").is_file(),
            "{krate}: README.md missing"
        );
        let lib = fs::read_to_string(dir.join("src/lib.rs")).expect("src/lib.rs");
        assert!(
            lib.contains("#![warn(missing_docs)]"),
            "{krate}: lib.rs must carry #![warn(missing_docs)]"
        );
        let lints = manifest.get("lints").and_then(|l| l.as_table());
        assert_eq!(
            lints
                .and_then(|l| l.get("workspace"))
                .and_then(|w| w.as_bool()),
            Some(true),
            "{krate}: [lints] workspace = true"
        );
    }
}

#[test]
fn internal_workspace_dependencies_carry_versions() {
    let root = workspace_root();
    let manifest = read_toml(&root.join("Cargo.toml"));
    let deps = manifest["workspace"]["dependencies"]
        .as_table()
        .expect("[workspace.dependencies]");
    for krate in allowed_internal_deps().keys() {
        let dep = deps
            .get(*krate)
            .and_then(|d| d.as_table())
            .unwrap_or_else(|| panic!("[workspace.dependencies] lacks {krate}"));
        assert!(dep.contains_key("path"), "{krate}: needs a path");
        assert!(
            dep.contains_key("version"),
            "{krate}: needs a version so dependants can be published"
        );
    }
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name();
        if name == "target" || name.to_string_lossy().starts_with('.') {
            continue;
        }
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn every_source_file_opens_with_a_module_doc() {
    let root = workspace_root();
    let mut files = Vec::new();
    for dir in ["crates", "xtask", "tests"] {
        rust_files(&root.join(dir), &mut files);
    }
    assert!(!files.is_empty());
    for file in files {
        let text = fs::read_to_string(&file).expect("readable source");
        assert!(
            text.trim_start().starts_with("//!"),
            "{} must open with a `//!` comment saying what it is",
            file.display()
        );
    }
}

#[test]
fn no_stubs_in_the_code() {
    let root = workspace_root();
    let mut files = Vec::new();
    for dir in ["crates", "xtask"] {
        rust_files(&root.join(dir), &mut files);
    }
    let forbidden = [concat!("todo", "!("), concat!("unimplemented", "!(")];
    for file in files {
        let text = fs::read_to_string(&file).expect("readable source");
        for stub in forbidden {
            assert!(!text.contains(stub), "{} contains {stub}", file.display());
        }
    }
}
