//! The viewer's background jobs give the CLI's maps, bit for bit: the same correspondence and
//! symmetry map from `isoscope correspond` / `isoscope symmetry` and from the viewer's jobs, on a
//! built-in pair and on a BCICP pair of `../shared/data` (skipped when absent, required with
//! ISOSCOPE_REQUIRE_DATA=1).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::sync::mpsc::channel;

use isoscope_viewer::compute::{self, Outcome, ShapeInput};
use isoscope_viewer::jobs::Progress;

/// The `isoscope` binary that `cargo test` built beside this test.
fn cli() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap();
    let bin = dir.join("isoscope");
    assert!(bin.is_file(), "{} not built", bin.display());
    bin
}

fn input(index: usize, path: &Path) -> ShapeInput {
    let m = isoscope_mesh::load_argument(path, &Default::default()).unwrap();
    ShapeInput {
        index,
        name: path.display().to_string(),
        mesh: Arc::new(m.mesh),
        topology: Arc::new(m.topology),
        distances: None,
        spectrum: None,
    }
}

fn ids(path: &Path) -> Vec<u32> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.trim().parse().unwrap())
        .collect()
}

fn same_maps_as_the_cli(x: &Path, y: &Path) {
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("map.txt");
    let sym = dir.path().join("sym.txt");
    for args in [
        vec![
            "correspond".as_ref(),
            x.as_os_str(),
            y.as_os_str(),
            "-o".as_ref(),
            map.as_os_str(),
        ],
        vec![
            "symmetry".as_ref(),
            x.as_os_str(),
            "-o".as_ref(),
            dir.path().join("s.ply").as_os_str(),
            "--partners".as_ref(),
            sym.as_os_str(),
        ],
    ] {
        let out = Command::new(cli()).arg("-q").args(&args).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let (sx, sy) = (input(0, x), input(1, y));
    let (tx, rx) = channel();
    let progress = Progress::default();
    compute::correspondence(&sx, &sy, &progress, &tx).unwrap();
    compute::symmetry(&sx, &progress, &tx).unwrap();
    drop(tx);
    let (mut corr, mut symmetry) = (None, None);
    for o in rx {
        match o {
            Outcome::Correspondence { result, .. } => corr = Some(result),
            Outcome::Symmetry { map, .. } => symmetry = Some(map),
            _ => {}
        }
    }
    assert!(
        corr.unwrap().map == ids(&map),
        "{}: the correspondence differs",
        x.display()
    );
    assert!(
        symmetry.unwrap().map == ids(&sym),
        "{}: the symmetry map differs",
        x.display()
    );
}

#[test]
fn the_viewer_maps_a_builtin_pair_as_the_cli_does() {
    same_maps_as_the_cli(
        Path::new("builtin:creature:28"),
        Path::new("builtin:creature:28:0.8"),
    );
}

#[test]
fn the_viewer_maps_a_large_pair_on_decimations_as_the_cli_does() {
    // 10,300 vertices: above the size where both run on decimations and lift the maps.
    same_maps_as_the_cli(
        Path::new("builtin:creature:110"),
        Path::new("builtin:creature:110:0.5"),
    );
}

#[test]
#[ignore = "a minute of work on two cores: run with --ignored"]
fn the_viewer_maps_a_52k_pair_and_its_symmetry_on_decimations() {
    let (sx, sy) = (
        input(0, Path::new("builtin:creature:248")),
        input(1, Path::new("builtin:creature:248:0.5")),
    );
    let (tx, rx) = channel();
    let progress = Progress::default();
    compute::correspondence(&sx, &sy, &progress, &tx).unwrap();
    compute::symmetry(&sx, &progress, &tx).unwrap();
    drop(tx);
    let n = sx.mesh.vertex_count();
    assert_eq!(n, 52642);
    let mut seen = 0;
    for o in rx {
        match o {
            Outcome::Correspondence { result, stable } => {
                // Same vertices in both poses: the identity is the truth.
                let right = result
                    .map
                    .iter()
                    .enumerate()
                    .filter(|(p, q)| *p == **q as usize)
                    .count();
                assert!(right > n / 4, "{right} of {n} exactly right");
                assert_eq!(stable.local_distortion.len(), n);
                seen += 1;
            }
            Outcome::Symmetry { map, .. } => {
                assert_eq!(map.map.len(), n);
                seen += 1;
            }
            Outcome::Distances { .. } => panic!("no full matrix on the multi-resolution path"),
            _ => {}
        }
    }
    assert_eq!(seen, 2);
}

#[test]
fn cancel_stops_a_map_on_decimations_in_the_lift() {
    let (sx, sy) = (
        input(0, Path::new("builtin:creature:110")),
        input(1, Path::new("builtin:creature:110:0.5")),
    );
    let progress = Arc::new(Progress::default());
    let job = {
        let progress = progress.clone();
        std::thread::spawn(move || {
            let (tx, _rx) = channel();
            compute::correspondence(&sx, &sy, &progress, &tx)
        })
    };
    // Cancel once the lift to full resolution has begun.
    let start = std::time::Instant::now();
    while progress.snapshot().0 != "anchor rows" {
        assert!(!job.is_finished(), "finished before the lift");
        assert!(start.elapsed().as_secs() < 600, "no lift after 10 minutes");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    progress.request_cancel();
    let e = job.join().unwrap().expect_err("cancelled");
    assert!(e.is::<isoscope_viewer::jobs::Cancelled>(), "{e:#}");
}

#[test]
fn the_viewer_maps_a_bcicp_pair_as_the_cli_does() {
    let root = std::env::var_os("ISOSCOPE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    let dir = root.join("bcicp5k/tosca");
    if !dir.is_dir() {
        assert!(
            std::env::var("ISOSCOPE_REQUIRE_DATA").as_deref() != Ok("1"),
            "ISOSCOPE_REQUIRE_DATA=1 but {} is missing",
            dir.display()
        );
        eprintln!("skipping: {} is missing", dir.display());
        return;
    }
    same_maps_as_the_cli(&dir.join("wolf0.off"), &dir.join("wolf2.off"));
}
