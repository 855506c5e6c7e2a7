//! The `isoscope` binary end to end: good runs, and every class of bad input giving one clear
//! line naming the file, exit code 2, no panic and no file written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn isoscope(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_isoscope"))
        .args(args)
        .env("ISOSCOPE_LOG", "error")
        .output()
        .expect("run isoscope")
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| r.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// Writes `bytes` to `dir/name` and checks that `info` and `convert` refuse it properly.
fn assert_refused(dir: &Path, name: &str, bytes: &[u8], needle: &str) {
    let input = dir.join(name);
    std::fs::write(&input, bytes).unwrap();
    let out_dir = dir.join(format!("out-{name}"));
    std::fs::create_dir_all(&out_dir).unwrap();
    let target = out_dir.join("converted.ply");
    for args in [
        vec!["info", input.to_str().unwrap()],
        vec!["convert", input.to_str().unwrap(), target.to_str().unwrap()],
        vec![
            "decimate",
            input.to_str().unwrap(),
            "--vertices",
            "10",
            "-o",
            out_dir.to_str().unwrap(),
        ],
    ] {
        let o = isoscope(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name} {args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        let lines: Vec<&str> = stderr.lines().collect();
        assert_eq!(lines.len(), 1, "{name}: expected one line, got {stderr:?}");
        assert!(lines[0].starts_with("error: "), "{name}: {stderr}");
        assert!(
            lines[0].contains(name),
            "{name}: the message must name the file: {stderr}"
        );
        assert!(
            lines[0].to_lowercase().contains(&needle.to_lowercase()),
            "{name}: expected {needle:?} in {stderr}"
        );
        assert!(
            files_in(&out_dir).is_empty(),
            "{name}: wrote {:?}",
            files_in(&out_dir)
        );
    }
}

const TRI_OFF: &str = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

fn binary_ply() -> Vec<u8> {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for v in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]] {
        for c in v {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    b.push(3);
    for i in [0i32, 1, 2] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

#[test]
fn every_bad_input_class_is_refused_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n# the face line is missing\n".to_vec(), "truncated"),
        ("bad_header.off", b"OFX\n3 1 0\n0 0 0\n".to_vec(), "expected an OFF header"),
        ("out_of_range.off", TRI_OFF.replace("3 0 1 2", "3 0 1 3").into_bytes(), "out of range"),
        ("negative.off", TRI_OFF.replace("3 0 1 2", "3 0 -1 2").into_bytes(), "negative vertex index"),
        ("nan.off", TRI_OFF.replace("1 0 0\n", "1 nan 0\n").into_bytes(), "not finite"),
        ("inf.obj", b"v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n".to_vec(), "not finite"),
        ("absurd.off", b"OFF\n900000000000 900000000000 0\n0 0 0\n".to_vec(), "bytes"),
        ("absurd.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\0\0\0\0".to_vec(), "bytes"),
        ("garbage.off", TRI_OFF.replace("1 0 0\n", "1 zebra 0\n").into_bytes(), "zebra"),
        ("garbage.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x3\n".to_vec(), "x3"),
        ("no_faces.off", b"OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n".to_vec(), "no valid triangle"),
        ("no_faces.obj", b"v 0 0 0\nv 1 0 0\n".to_vec(), "no valid triangle"),
        ("degenerate.off", b"OFF\n4 2 0\n0 0 0\n1 0 0\n2 0 0\n0 1 0\n3 0 1 2\n3 0 0 3\n".to_vec(), "no valid triangle"),
        ("broken.gltf", b"{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [ {".to_vec(), "invalid gltf"),
        ("broken.glb", b"glTF\x02\0\0\0\xff\xff\0\0\x10\0\0\0JSON{}".to_vec(), "invalid gltf"),
        ("truncated.ply", { let b = binary_ply(); b[..b.len() - 5].to_vec() }, "truncated"),
        ("truncated_header.ply", b"ply\nformat ascii 1.0\nelement vertex 3\n".to_vec(), "end_header"),
        ("mesh.stl", b"solid x\nendsolid x\n".to_vec(), "unknown mesh format"),
    ];
    for (name, bytes, needle) in &cases {
        assert_refused(d, name, bytes, needle);
    }
    // The good twin of the truncated binary PLY loads.
    std::fs::write(d.join("good.ply"), binary_ply()).unwrap();
    assert_eq!(
        isoscope(&["info", d.join("good.ply").to_str().unwrap()])
            .status
            .code(),
        Some(0)
    );
}

#[test]
fn missing_file_and_usage_errors() {
    let o = isoscope(&["info", "/nonexistent/dir/mesh.off"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("/nonexistent/dir/mesh.off") && e.lines().count() == 1,
        "{e}"
    );
    assert_eq!(isoscope(&["info"]).status.code(), Some(2));
    assert_eq!(isoscope(&["frobnicate"]).status.code(), Some(2));
    assert_eq!(
        isoscope(&["shapes", "teapot", "-r", "8", "-o", "/tmp/x.ply"])
            .status
            .code(),
        Some(2)
    );
    for cmd in ["info", "decimate", "convert", "shapes"] {
        let o = isoscope(&[cmd, "--help"]);
        assert_eq!(o.status.code(), Some(0), "{cmd} --help");
        assert!(String::from_utf8_lossy(&o.stdout).contains("Usage"));
    }
}

#[test]
fn shapes_info_convert_decimate_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ply = d.join("creature.ply");
    let sym = d.join("creature.sym.txt");
    let o = isoscope(&[
        "shapes",
        "creature",
        "--resolution",
        "40",
        "--pose",
        "0.5",
        "-o",
        ply.to_str().unwrap(),
        "--symmetry",
        sym.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = isoscope(&["info", "--json", ply.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let n = v[0]["vertices"].as_u64().unwrap() as usize;
    assert_eq!(v[0]["genus"], 0);
    assert_eq!(v[0]["closed"], true);
    let partners: Vec<usize> = std::fs::read_to_string(&sym)
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    assert_eq!(partners.len(), n);
    assert!(partners.iter().enumerate().all(|(v, &p)| partners[p] == v));

    // Every writable format round-trips the counts.
    for ext in ["off", "obj", "glb", "gltf", "ply"] {
        let out = d.join(format!("c.{ext}"));
        let o = isoscope(&[
            "convert",
            ply.to_str().unwrap(),
            out.to_str().unwrap(),
            "--ascii",
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{ext}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let o = isoscope(&["info", "--json", out.to_str().unwrap()]);
        let w: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(w[0]["vertices"], v[0]["vertices"], "{ext}");
        assert_eq!(w[0]["triangles"], v[0]["triangles"], "{ext}");
    }

    // Shared-topology decimation of two poses writes meshes with identical faces and id lists.
    let p2 = d.join("creature2.off");
    isoscope(&[
        "shapes",
        "creature",
        "-r",
        "40",
        "--pose",
        "1",
        "-o",
        p2.to_str().unwrap(),
    ]);
    let out = d.join("dec");
    let o = isoscope(&[
        "decimate",
        ply.to_str().unwrap(),
        p2.to_str().unwrap(),
        "--vertices",
        "500",
        "-o",
        out.to_str().unwrap(),
        "--format",
        "off",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let faces = |p: &Path| -> Vec<String> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("3 "))
            .map(String::from)
            .collect()
    };
    assert_eq!(
        faces(&out.join("creature.off")),
        faces(&out.join("creature2.off"))
    );
    assert_eq!(
        std::fs::read_to_string(out.join("creature.kept.txt")).unwrap(),
        std::fs::read_to_string(out.join("creature2.kept.txt")).unwrap()
    );

    // Meshes that do not share connectivity are refused, and nothing is written.
    let other = d.join("sphere.off");
    isoscope(&[
        "shapes",
        "icosphere",
        "-r",
        "10",
        "-o",
        other.to_str().unwrap(),
    ]);
    let out2 = d.join("dec2");
    let o = isoscope(&[
        "decimate",
        ply.to_str().unwrap(),
        other.to_str().unwrap(),
        "--vertices",
        "300",
        "-o",
        out2.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("identical connectivity"));
    assert!(!out2.exists());

    // Unreferenced vertices are dropped on conversion, and --kept-ids records the old ids.
    let holey = d.join("holey.off");
    std::fs::write(
        &holey,
        "OFF\n5 1 0\n9 9 9\n0 0 0\n1 0 0\n8 8 8\n0 1 0\n3 1 2 4\n",
    )
    .unwrap();
    let kept = d.join("holey.kept.txt");
    let o = isoscope(&[
        "convert",
        holey.to_str().unwrap(),
        d.join("holey.ply").to_str().unwrap(),
        "--kept-ids",
        kept.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(std::fs::read_to_string(&kept).unwrap(), "1\n2\n4\n");

    // Built-in shapes are valid mesh arguments.
    let o = isoscope(&["info", "builtin:creature:32", "builtin:torus"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).contains("euler / genus  0 / 1"));
}

#[test]
fn distances_matrices_fields_and_determinism() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |name: &str| d.join(name).to_str().unwrap().to_string();
    let mesh = "builtin:creature:30:0.5";
    let run = |args: &[&str]| {
        let o = isoscope(args);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    run(&[
        "distances",
        mesh,
        "-o",
        &p("t1.npy"),
        "--threads",
        "1",
        "-q",
    ]);
    run(&[
        "distances",
        mesh,
        "-o",
        &p("t2.npy"),
        "--threads",
        "2",
        "-q",
    ]);
    run(&["distances", mesh, "-o", &p("st.npy"), "--stream", "-q"]);
    let t1 = std::fs::read(p("t1.npy")).unwrap();
    assert!(
        t1 == std::fs::read(p("t2.npy")).unwrap(),
        "--threads 1 and 2 differ"
    );
    assert!(
        t1 == std::fs::read(p("st.npy")).unwrap(),
        "streamed and in-memory differ"
    );
    let (rows, cols, data) = isoscope_geodesic::npy::read_matrix(&d.join("t1.npy")).unwrap();
    assert_eq!(rows, cols);
    assert!((0..rows).all(|i| data[i * cols + i] == 0.0));

    run(&["distances", mesh, "-o", &p("sym.npy"), "--symmetrize", "-q"]);
    run(&[
        "distances",
        mesh,
        "-o",
        &p("sym_stream.npy"),
        "--symmetrize",
        "--stream",
        "-q",
    ]);
    assert!(std::fs::read(p("sym.npy")).unwrap() == std::fs::read(p("sym_stream.npy")).unwrap());
    let (_, _, s) = isoscope_geodesic::npy::read_matrix(&d.join("sym.npy")).unwrap();
    assert!((0..rows).all(|i| (0..cols).all(|j| s[i * cols + j] == s[j * cols + i])));

    // K farthest-point sources, a source file, and the Dijkstra backend.
    let o = isoscope(&[
        "distances",
        mesh,
        "-o",
        &p("k.npy"),
        "--sources",
        "12",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        (v["rows"].as_u64(), v["cols"].as_u64()),
        (Some(12), Some(cols as u64))
    );
    std::fs::write(d.join("ids.txt"), "0\n# a comment\n5\n7\n").unwrap();
    run(&[
        "distances",
        mesh,
        "-o",
        &p("ids.npy"),
        "--backend",
        "fim",
        "--sources",
        &p("ids.txt"),
        "-q",
    ]);
    run(&[
        "distances",
        mesh,
        "-o",
        &p("dj.npy"),
        "--sources",
        &p("ids.txt"),
        "--backend",
        "dijkstra",
        "-q",
    ]);
    // The batched FIM: the same for any thread count, symmetrised the same in memory and on disk,
    // and close to the default (fast-marching) matrix.
    for (name, threads) in [("fim1.npy", "1"), ("fim2.npy", "2")] {
        run(&[
            "distances",
            mesh,
            "-o",
            &p(name),
            "--backend",
            "fim",
            "--threads",
            threads,
            "-q",
        ]);
    }
    assert!(std::fs::read(p("fim1.npy")).unwrap() == std::fs::read(p("fim2.npy")).unwrap());
    for (name, stream) in [("fim_sym.npy", false), ("fim_sym_st.npy", true)] {
        let mut args = vec!["distances", mesh, "--backend", "fim", "--symmetrize", "-q"];
        if stream {
            args.push("--stream");
        }
        let out = p(name);
        args.extend(["-o", &out]);
        run(&args);
    }
    assert!(
        std::fs::read(p("fim_sym.npy")).unwrap() == std::fs::read(p("fim_sym_st.npy")).unwrap()
    );
    let (_, _, fim) = isoscope_geodesic::npy::read_matrix(&d.join("fim1.npy")).unwrap();
    let diam = data.iter().copied().fold(0.0f32, f32::max);
    assert!(
        fim.iter()
            .zip(&data)
            .all(|(a, b)| (a - b).abs() < 0.02 * diam),
        "fmm and fim disagree"
    );
    let (_, _, ids) = isoscope_geodesic::npy::read_matrix(&d.join("ids.npy")).unwrap();
    let (_, _, dj) = isoscope_geodesic::npy::read_matrix(&d.join("dj.npy")).unwrap();
    assert_eq!(&ids[cols..2 * cols], &fim[5 * cols..6 * cols]);
    assert!(ids.iter().zip(&dj).all(|(f, g)| *f <= *g + 1e-4));

    // A distance field as a PLY scalar.
    run(&[
        "distances",
        mesh,
        "--from",
        "3,9",
        "-o",
        &p("field.ply"),
        "-q",
    ]);
    let ply = std::fs::read(p("field.ply")).unwrap();
    let head = String::from_utf8_lossy(&ply[..400]);
    assert!(
        head.contains("property float dist_3") && head.contains("property float dist_9"),
        "{head}"
    );

    // Refusals: exit 2, one line, nothing written.
    std::fs::write(d.join("bad_ids.txt"), "0\n999999\n").unwrap();
    for (args, needle) in [
        (
            vec![
                "distances",
                mesh,
                "-o",
                &p("x.npy"),
                "--sources",
                &p("bad_ids.txt"),
            ],
            "bad_ids.txt:2",
        ),
        (vec!["distances", mesh, "-o", &p("x.txt")], ".npy"),
        (
            vec!["distances", mesh, "-o", &p("x.ply"), "--from", "999999"],
            "out of range",
        ),
        (
            vec![
                "distances",
                mesh,
                "-o",
                &p("x.npy"),
                "--sources",
                "5",
                "--symmetrize",
            ],
            "all pairs",
        ),
    ] {
        let o = isoscope(&args);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(needle) && e.lines().count() == 1, "{e}");
    }
    assert!(!d.join("x.npy").exists() && !d.join("x.ply").exists() && !d.join("x.txt").exists());
}

#[test]
fn gpu_and_auto_backends_agree_with_the_cpu_engine() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |name: &str| d.join(name).to_str().unwrap().to_string();
    let mesh = "builtin:creature:30:0.5";
    // The GPU solves the FIM's problem; `auto` without a hardware GPU is the default CPU engine.
    for (name, backend) in [("cpu.npy", "fim"), ("cpu_fmm.npy", "fmm")] {
        let cpu = isoscope(&[
            "distances",
            mesh,
            "--backend",
            backend,
            "-o",
            &p(name),
            "-q",
        ]);
        assert_eq!(cpu.status.code(), Some(0));
    }
    let gpu = isoscope(&[
        "distances",
        mesh,
        "--backend",
        "gpu",
        "--json",
        "-o",
        &p("gpu.npy"),
    ]);
    if gpu.status.code() != Some(0) {
        let err = String::from_utf8_lossy(&gpu.stderr).to_string();
        assert!(
            !isoscope_gpu::testing::adapter_required(),
            "--backend gpu failed where an adapter is required: {err}"
        );
        assert!(err.contains("adapter"), "{err}");
        eprintln!("SKIPPED: {err}");
        return;
    }
    let json: serde_json::Value = serde_json::from_slice(&gpu.stdout).unwrap();
    assert!(
        json["engine"].as_str().unwrap().starts_with("gpu: "),
        "{json}"
    );
    // Streamed GPU rows are the same file as in-memory ones.
    let streamed = isoscope(&[
        "distances",
        mesh,
        "--backend",
        "gpu",
        "--stream",
        "--gpu-batch",
        "16",
        "-q",
        "-o",
        &p("gpu_st.npy"),
    ]);
    assert_eq!(
        streamed.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&streamed.stderr)
    );
    assert_eq!(
        std::fs::read(p("gpu.npy")).unwrap(),
        std::fs::read(p("gpu_st.npy")).unwrap()
    );
    // Another kernel (the default on lavapipe is `sweep`) solves the same problem.
    let jacobi = isoscope(&[
        "distances",
        mesh,
        "--backend",
        "gpu",
        "--gpu-kernel",
        "jacobi",
        "--json",
        "-o",
        &p("gpu_jacobi.npy"),
    ]);
    assert_eq!(
        jacobi.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&jacobi.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&jacobi.stdout).unwrap();
    assert!(
        json["engine"]
            .as_str()
            .unwrap()
            .ends_with("(jacobi kernel)"),
        "{json}"
    );
    // `auto` uses a hardware GPU or falls back to the CPU engine (fmm).
    let auto = isoscope(&[
        "distances",
        mesh,
        "--backend",
        "auto",
        "--json",
        "-o",
        &p("auto.npy"),
    ]);
    assert_eq!(
        auto.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&auto.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&auto.stdout).unwrap();
    let engine = json["engine"].as_str().unwrap();
    assert!(engine == "fmm" || engine.starts_with("gpu: "), "{engine}");
    let read = |name: &str| {
        isoscope_geodesic::npy::read_matrix(&d.join(name))
            .unwrap()
            .2
    };
    let auto_reference = if engine == "fmm" {
        "cpu_fmm.npy"
    } else {
        "cpu.npy"
    };
    for (name, reference) in [
        ("gpu.npy", "cpu.npy"),
        ("gpu_jacobi.npy", "cpu.npy"),
        ("auto.npy", auto_reference),
    ] {
        let want = read(reference);
        let got = read(name);
        let max = got
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        let diam = want.iter().copied().fold(0.0f32, f32::max);
        assert!(
            max <= 1e-4 * diam,
            "{name}: max |diff| {max} (diameter {diam})"
        );
    }
}

#[test]
fn without_any_vulkan_driver_gpu_is_a_clear_error_and_auto_falls_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.npy");
    let run = |backend: &str| {
        Command::new(env!("CARGO_BIN_EXE_isoscope"))
            .args([
                "distances",
                "builtin:creature:24",
                "--backend",
                backend,
                "-o",
            ])
            .arg(&out)
            .env("ISOSCOPE_LOG", "warn")
            // The Vulkan loader then finds no driver at all.
            .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
            .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
            .output()
            .unwrap()
    };
    let gpu = run("gpu");
    let err = String::from_utf8_lossy(&gpu.stderr);
    assert_eq!(gpu.status.code(), Some(1), "{err}");
    assert!(
        err.contains("--backend gpu") && err.contains("adapter"),
        "{err}"
    );
    assert!(!out.exists(), "no output after a failure");
    let auto = run("auto");
    let err = String::from_utf8_lossy(&auto.stderr);
    assert_eq!(auto.status.code(), Some(0), "{err}");
    assert!(err.contains("using the CPU engine"), "{err}");
    assert!(out.exists());
}

#[test]
fn spectrum_from_a_mesh_and_from_a_cached_matrix() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |name: &str| d.join(name).to_str().unwrap().to_string();
    let mesh = "builtin:creature:24:0.5";
    let run = |args: &[&str]| {
        let o = isoscope(args);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        o
    };
    let a = run(&["spectrum", mesh, "-k", "6", "--json", "-o", &p("a.npz")]);
    run(&["distances", mesh, "--symmetrize", "-q", "-o", &p("D.npy")]);
    let b = run(&[
        "spectrum",
        &p("D.npy"),
        "-k",
        "6",
        "--json",
        "-o",
        &p("b.npz"),
    ]);
    let va: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    let vb: serde_json::Value = serde_json::from_slice(&b.stdout).unwrap();
    assert_eq!(
        va["values"], vb["values"],
        "mesh and cached matrix give the same spectrum"
    );
    assert_eq!(
        std::fs::read(p("a.npz")).unwrap(),
        std::fs::read(p("b.npz")).unwrap()
    );
    let values: Vec<f64> = va["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(
        values.windows(2).all(|w| w[0].abs() >= w[1].abs()),
        "{values:?}"
    );
    // Nyström from 200 farthest-point landmark rows: the leading eigenvalues within 2 %.
    let c = run(&[
        "spectrum",
        mesh,
        "--landmarks",
        "200",
        "-k",
        "6",
        "--json",
        "-o",
        &p("n.npz"),
    ]);
    let vc: serde_json::Value = serde_json::from_slice(&c.stdout).unwrap();
    for j in 0..4 {
        let (x, e) = (vc["values"][j].as_f64().unwrap(), values[j]);
        assert!(
            (x - e).abs() <= 0.02 * e.abs(),
            "λ{j}: Nyström {x}, exact {e}"
        );
    }
    assert!(d.join("n.npz").exists());
    // A zip archive: local header magic first, end-of-central-directory record last.
    let z = std::fs::read(p("a.npz")).unwrap();
    assert_eq!(&z[..4], b"PK\x03\x04");
    assert_eq!(&z[z.len() - 22..z.len() - 18], b"PK\x05\x06");
    // Bad requests: exit 2, no file.
    for (args, needle) in [
        (
            vec!["spectrum", mesh, "-k", "0", "-o", &p("c.npz")][..].to_vec(),
            "-k 0",
        ),
        (vec!["spectrum", mesh, "-o", &p("c.npy")], ".npz"),
        (
            vec!["spectrum", mesh, "--landmarks", "0", "-o", &p("c.npz")],
            "--landmarks 0",
        ),
        (
            vec!["spectrum", &p("D.npy"), "-k", "100000", "-o", &p("c.npz")],
            "-k 100000",
        ),
    ] {
        let o = isoscope(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{err}");
        assert!(!d.join("c.npz").exists() && !d.join("c.npy").exists());
    }
}

#[test]
fn symmetry_of_the_creature_matches_its_mirror() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |name: &str| d.join(name).to_str().unwrap().to_string();
    let made = isoscope(&[
        "shapes",
        "creature",
        "--vertices",
        "1200",
        "-o",
        &p("c.off"),
        "--symmetry",
        &p("truth.txt"),
    ]);
    assert_eq!(
        made.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let o = isoscope(&[
        "symmetry",
        &p("c.off"),
        "-o",
        &p("sym.ply"),
        "--partners",
        &p("map.txt"),
        "--gt",
        &p("truth.txt"),
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let err = json["mean_error"].as_f64().unwrap();
    assert!(err <= 0.02, "mean error {err}");
    // Every stage timed, in order: the shape's, then the map's own (its search first).
    let stages: Vec<(String, f64)> = serde_json::from_value(json["stages"].clone()).unwrap();
    let names: Vec<&str> = stages.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names[..4],
        ["load", "distances", "spectrum", "symmetry search"],
        "{names:?}"
    );
    let total: f64 = stages.iter().map(|(_, s)| s).sum();
    let seconds = json["seconds"].as_f64().unwrap();
    assert!(
        stages.iter().all(|(_, s)| *s >= 0.0) && total <= seconds,
        "{stages:?} in {seconds} s"
    );
    let map = std::fs::read_to_string(p("map.txt")).unwrap();
    let truth = std::fs::read_to_string(p("truth.txt")).unwrap();
    assert_eq!(map.lines().count(), truth.lines().count());
    let info = isoscope(&["info", &p("sym.ply")]);
    assert_eq!(info.status.code(), Some(0));
    // A truth file of the wrong length is a usage error.
    std::fs::write(p("short.txt"), "0\n1\n").unwrap();
    let bad = isoscope(&[
        "symmetry",
        &p("c.off"),
        "-o",
        &p("x.ply"),
        "--truth",
        &p("short.txt"),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("2 ids"));
    assert!(!d.join("x.ply").exists());
}

#[test]
fn demo_runs_the_whole_chain_and_meets_the_creature_targets() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = isoscope(&[
        "demo",
        "--vertices",
        "1200",
        "--json",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        json["symmetry_mean_error"].as_f64().unwrap() <= 0.02,
        "{json}"
    );
    assert!(
        json["correspondence_mean_error"].as_f64().unwrap() <= 0.02,
        "{json}"
    );
    for f in ["rest.ply", "bent.ply", "map.txt", "report.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report, json);
}

#[test]
fn correspond_evaluate_and_stable_on_two_poses() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |name: &str| d.join(name).to_str().unwrap().to_string();
    let run = |args: &[&str]| {
        let o = isoscope(args);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        o
    };
    run(&[
        "shapes",
        "creature",
        "--vertices",
        "1000",
        "-o",
        &p("x.off"),
        "--symmetry",
        &p("sym.txt"),
    ]);
    run(&[
        "shapes",
        "creature",
        "--vertices",
        "1000",
        "--pose",
        "1",
        "-o",
        &p("y.off"),
    ]);
    let o = run(&[
        "correspond",
        &p("x.off"),
        &p("y.off"),
        "-o",
        &p("map.txt"),
        "--fields",
        &p("xf.ply"),
        "--gt",
        "identity",
        "--flip",
        &p("sym.txt"),
        "--json",
    ]);
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let e = &json["evaluation"];
    assert!(e["mean_error"].as_f64().unwrap() <= 0.02, "{json}");
    // A map named .npy is a numpy array with the same ids.
    run(&[
        "correspond",
        &p("x.off"),
        &p("y.off"),
        "-o",
        &p("map.npy"),
        "-q",
    ]);
    let bytes = std::fs::read(p("map.npy")).unwrap();
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    let text: Vec<u32> = std::fs::read_to_string(p("map.txt"))
        .unwrap()
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    let header = bytes.len() - 4 * text.len();
    assert!(String::from_utf8_lossy(&bytes[..header]).contains("'<u4'"));
    let ids: Vec<u32> = bytes[header..]
        .chunks_exact(4)
        .map(|b| u32::from_le_bytes(b.try_into().unwrap()))
        .collect();
    assert_eq!(ids, text);
    // `isoscope evaluate` of a map file against the identity, and more arguments.
    let evaluate = |map: &str, more: &[&str]| {
        let (x, y, map) = (p("x.off"), p("y.off"), p(map));
        let mut args = vec!["evaluate", &x, &y, "--map", &map, "--gt", "identity"];
        args.extend_from_slice(more);
        isoscope(&args)
    };
    // evaluate reproduces the number from the written map, text or numpy.
    let sym = p("sym.txt");
    for map in ["map.txt", "map.npy"] {
        let o = evaluate(map, &["--flip", &sym, "--json"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let ev: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(ev["mean_error"], e["mean_error"], "{map}");
    }
    // Stable regions under the identity (the truth) and under a scrambled map.
    let n = std::fs::read_to_string(p("map.txt"))
        .unwrap()
        .lines()
        .count();
    let ids: String = (0..n).map(|i| format!("{i}\n")).collect();
    std::fs::write(p("id.txt"), ids).unwrap();
    let o = run(&[
        "stable",
        &p("x.off"),
        &p("y.off"),
        "--map",
        &p("id.txt"),
        "-o",
        &p("st.ply"),
        "--json",
    ]);
    // The truth of an isometric pair is stable nearly everywhere (ε from Y's spectrum, not the
    // median that put half of X in S_XY whatever the map), a scrambled map nearly nowhere.
    let st: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(st["stable_share"].as_f64().unwrap() >= 0.95, "{st}");
    assert!(st["mean_local_distortion"].as_f64().unwrap() < 0.05, "{st}");
    let scrambled: String = (0..n).map(|i| format!("{}\n", (i * 7919) % n)).collect();
    std::fs::write(p("scrambled.txt"), scrambled).unwrap();
    let o = run(&[
        "stable",
        &p("x.off"),
        &p("y.off"),
        "--map",
        &p("scrambled.txt"),
        "-o",
        &p("st2.ply"),
        "--json",
    ]);
    let st: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(st["stable_share"].as_f64().unwrap() <= 0.2, "{st}");
    assert!(st["mean_local_distortion"].as_f64().unwrap() > 0.3, "{st}");
    // A .npy map with one id out of range, and a text map of the wrong length: exit 2, the
    // file and the problem named.
    let mut bad_ids = bytes.clone();
    let last = bad_ids.len() - 4;
    bad_ids[last..].copy_from_slice(&u32::MAX.to_le_bytes());
    std::fs::write(p("bad.npy"), bad_ids).unwrap();
    std::fs::write(p("short.txt"), "0\n").unwrap();
    let out_of_range = format!("entry {}", text.len() - 1);
    for (map, problem) in [("bad.npy", out_of_range.as_str()), ("short.txt", "1 ids")] {
        let bad = evaluate(map, &[]);
        assert_eq!(bad.status.code(), Some(2), "{map}");
        let said = String::from_utf8_lossy(&bad.stderr);
        assert!(said.contains(map) && said.contains(problem), "{said}");
    }
}

#[test]
fn render_writes_a_png_of_a_field_and_refuses_bad_fields() {
    let required = isoscope_gpu::testing::adapter_required();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.png");
    let o = isoscope(&[
        "render",
        "builtin:creature:32",
        "--from",
        "5",
        "--isolines",
        "8",
        "--size",
        "320x240",
        "--json",
        "-o",
        out.to_str().unwrap(),
    ]);
    if !o.status.success() && !required && String::from_utf8_lossy(&o.stderr).contains("adapter") {
        eprintln!("SKIPPED: no GPU adapter for render");
        return;
    }
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(report["width"], 320);
    assert!(report["non_blank"].as_f64().unwrap() > 0.1, "{report}");
    let png = std::fs::read(&out).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // A field that is not there: exit 2, a message naming it, no file.
    let bad = dir.path().join("bad.png");
    let o = isoscope(&[
        "render",
        "builtin:creature:32",
        "--field",
        "phi",
        "-o",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--field phi"));
    assert!(!bad.exists());
    let o = isoscope(&[
        "render",
        "builtin:creature:32",
        "--from",
        "99999",
        "-o",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!bad.exists());
}

#[test]
fn benchmark_maps_large_shapes_on_decimations_without_their_matrices() {
    // Two 7k creature poses (above the default 6000): the pair runs on decimations, no matrix of
    // either shape is cached, the error comes from rows of at most 2000 truth points, and the
    // stable-region columns (which need the full matrices) are left empty.
    let dir = tempfile::tempdir().unwrap();
    for (name, pose) in [("big0", 0.0), ("big1", 0.5)] {
        let s = isoscope_mesh::shapes::creature_with_vertices(7000, pose);
        isoscope_mesh::save(
            &dir.path().join(format!("{name}.off")),
            &s.mesh,
            &Default::default(),
        )
        .unwrap();
    }
    let pairs = dir.path().join("pairs.txt");
    std::fs::write(&pairs, "big0\tbig1\n").unwrap();
    let out = dir.path().join("out");
    let o = isoscope(&[
        "benchmark",
        pairs.to_str().unwrap(),
        "--gt",
        "identity",
        "-q",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("pairs.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
    let n: usize = col("points").parse().unwrap();
    assert!((1000..=2000).contains(&n), "{n} points");
    let mean: f64 = col("mean_counted").parse().unwrap();
    assert!(mean < 0.03, "mean error {mean}");
    assert_eq!(col("stable_share"), "");
    let cached: Vec<PathBuf> = files_in(&out.join("cache"))
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "npy"))
        .collect();
    assert!(cached.is_empty(), "{cached:?}");
}

#[test]
fn benchmark_runs_resumes_and_writes_its_outputs() {
    // Three poses of the creature (shared topology), BCICP-style files: meshes, corres/*.vts
    // (every 7th vertex, 1-based) and corres/*.sym.vts (their mirror images).
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir_all(data.join("corres")).unwrap();
    for (i, pose) in [0.0, 0.5, 1.0].into_iter().enumerate() {
        let s = isoscope_mesh::shapes::build("creature", 24, pose).unwrap();
        let name = format!("crit{i}");
        isoscope_mesh::save(
            &data.join(format!("{name}.off")),
            &s.mesh,
            &Default::default(),
        )
        .unwrap();
        let pts: Vec<usize> = (0..s.mesh.vertex_count()).step_by(7).collect();
        let vts: String = pts.iter().map(|p| format!("{}\n", p + 1)).collect();
        let sym: String = pts
            .iter()
            .map(|&p| format!("{}\n", s.symmetry[p] + 1))
            .collect();
        std::fs::write(data.join(format!("corres/{name}.vts")), vts).unwrap();
        std::fs::write(data.join(format!("corres/{name}.sym.vts")), sym).unwrap();
    }
    let pairs = data.join("pairs.txt");
    std::fs::write(&pairs, "crit0\tcrit1\ncrit0\tcrit2\n").unwrap();
    let out = dir.path().join("out");
    let report = dir.path().join("report.html");
    let args = [
        "benchmark",
        pairs.to_str().unwrap(),
        "--symmetry",
        "-q",
        "-o",
        out.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--json",
    ];
    let o = isoscope(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["computed_now"], 2);
    assert_eq!(s["all"]["maps"], 2);
    assert!(s["all"]["mean_forgiven"].as_f64().unwrap() < 0.05, "{s}");
    assert_eq!(s["symmetry"]["maps"], 3);
    // Each symmetry map's ε, averaged per class; correspondences have none.
    let eps = s["symmetry"]["epsilon"].as_f64().unwrap();
    assert!(eps > 0.0 && eps < 0.5, "{s}");
    assert!(s["all"]["epsilon"].is_null(), "{s}");
    let classes = s["symmetry_classes"].as_object().unwrap();
    assert!(!classes.is_empty() && classes.values().all(|c| c["epsilon"].as_f64().is_some()));
    // The stable regions of poses bent isometrically: nothing distorted by the truth (so no
    // AUC), a good part of X stable under the map found (0.48 when written).
    let st = &s["all"]["stable"];
    assert_eq!(st["distorted"].as_f64(), Some(0.0), "{st}");
    assert!(st["auc_stability"].is_null(), "{st}");
    assert!(st["share"].as_f64().unwrap() >= 0.3, "{st}");
    assert_eq!(st["precision"].as_f64(), Some(1.0), "{st}");
    for f in [
        "pairs.csv",
        "symmetry.csv",
        "summary.json",
        "curves.svg",
        "curves.png",
        "classes.svg",
        "classes.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let html = std::fs::read_to_string(&report).unwrap();
    assert!(html.contains("<svg") && html.contains("crit0") && html.contains("Stable regions"));
    // A rerun computes nothing and reports the same numbers.
    let o2 = isoscope(&args);
    let s2: serde_json::Value = serde_json::from_slice(&o2.stdout).unwrap();
    assert_eq!(s2["computed_now"], 0);
    assert_eq!(s2["all"], s["all"]);
    // An edited mesh: only its pair (and its symmetry map) is computed again, never mixed in.
    let bent = isoscope_mesh::shapes::build("creature", 24, 0.9).unwrap();
    isoscope_mesh::save(&data.join("crit2.off"), &bent.mesh, &Default::default()).unwrap();
    let o4 = isoscope(&args);
    assert!(
        o4.status.success(),
        "{}",
        String::from_utf8_lossy(&o4.stderr)
    );
    let s4: serde_json::Value = serde_json::from_slice(&o4.stdout).unwrap();
    assert_eq!(s4["computed_now"], 1, "{s4}");
    assert_eq!(s4["all"]["maps"], 2);
    // Rows another version of the code wrote are all recomputed.
    let key_file = out.join("run-key.json");
    let mut key: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&key_file).unwrap()).unwrap();
    key["code"] = "0000000000000000".into();
    std::fs::write(&key_file, key.to_string()).unwrap();
    let o5 = isoscope(&args);
    let s5: serde_json::Value = serde_json::from_slice(&o5.stdout).unwrap();
    assert_eq!(s5["computed_now"], 2, "{s5}");
    for field in ["mean_counted", "mean_forgiven", "c_xy", "stable"] {
        assert_eq!(
            s5["all"][field], s4["all"][field],
            "{field}: the same code, the same rows"
        );
    }
    // Other options (--config) are other settings: every row is computed again.
    let config = dir.path().join("options.json");
    std::fs::write(&config, r#"{"correspond": {"finalists": 1}}"#).unwrap();
    let with_config = [&args[..], &["--config", config.to_str().unwrap()]].concat();
    let o6 = isoscope(&with_config);
    assert!(
        o6.status.success(),
        "{}",
        String::from_utf8_lossy(&o6.stderr)
    );
    let s6: serde_json::Value = serde_json::from_slice(&o6.stdout).unwrap();
    assert_eq!(s6["computed_now"], 2, "{s6}");
    // A field neither analysis has is refused before any work, naming the file and the field.
    std::fs::write(&config, r#"{"correspond": {"finalist": 1}}"#).unwrap();
    let o7 = isoscope(&with_config);
    assert_eq!(o7.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o7.stderr);
    assert!(
        err.contains("options.json") && err.contains("finalist"),
        "{err}"
    );
    // A mesh that does not parse fails its own pairs (named in summary.json and on stderr, exit
    // 1); the other pairs still run and their rows are written.
    std::fs::write(data.join("broken.off"), "OFF\n3 1 0\n0 0 0\n1 0 0\n").unwrap();
    std::fs::copy(
        data.join("corres/crit1.vts"),
        data.join("corres/broken.vts"),
    )
    .unwrap();
    let with_broken = data.join("with_broken.txt");
    std::fs::write(&with_broken, "crit0\tcrit1\ncrit0\tbroken\ncrit1\tcrit2\n").unwrap();
    let o8_out = dir.path().join("o8");
    let o8 = isoscope(&[
        "benchmark",
        with_broken.to_str().unwrap(),
        "-q",
        "--json",
        "-o",
        o8_out.to_str().unwrap(),
    ]);
    assert_eq!(o8.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o8.stderr);
    assert!(
        err.contains("1 of 3 maps failed") && err.contains("broken"),
        "{err}"
    );
    let s8: serde_json::Value = serde_json::from_slice(&o8.stdout).unwrap();
    assert_eq!(s8["computed_now"], 2, "{s8}");
    assert_eq!(s8["failed"][0]["what"], "crit0 → broken", "{s8}");
    assert!(
        s8["failed"][0]["error"]
            .as_str()
            .unwrap()
            .contains("broken.off"),
        "{s8}"
    );
    assert_eq!(read_rows_count(&o8_out.join("pairs.csv")), 2);
    // A missing ground-truth file is refused up front, naming it.
    std::fs::remove_file(data.join("corres/crit2.vts")).unwrap();
    let o3 = isoscope(&[
        "benchmark",
        pairs.to_str().unwrap(),
        "-o",
        dir.path().join("o3").to_str().unwrap(),
    ]);
    assert_eq!(o3.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o3.stderr).contains("crit2.vts"));
}

/// Data rows of a CSV (lines after the header).
fn read_rows_count(csv: &Path) -> usize {
    std::fs::read_to_string(csv)
        .unwrap()
        .lines()
        .skip(1)
        .count()
}

#[test]
fn reproduce_prints_the_tables_and_reruns_from_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    let tosca = dir.path().join("tosca");
    std::fs::create_dir_all(&tosca).unwrap();
    for (i, pose) in [0.0, 0.6].into_iter().enumerate() {
        let s = isoscope_mesh::shapes::build("creature", 32, pose).unwrap();
        isoscope_mesh::save(
            &tosca.join(format!("cat{i}.off")),
            &s.mesh,
            &Default::default(),
        )
        .unwrap();
    }
    let out = dir.path().join("out");
    let args = [
        "reproduce",
        "tosca",
        tosca.to_str().unwrap(),
        "--vertices",
        "400",
        "-o",
        out.to_str().unwrap(),
    ];
    let o = isoscope(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for needle in [
        "Table 1",
        "Table 2",
        "Table 3",
        "| cat |",
        "0.282",
        "Blended Intrinsic Maps",
    ] {
        assert!(text.contains(needle), "{needle} missing from\n{text}");
    }
    assert!(String::from_utf8_lossy(&o.stderr).contains("class horse not in"));
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    let cat = &r["classes"][0];
    assert_eq!(cat["class"], "cat");
    assert_eq!(cat["pairs"].as_array().unwrap().len(), 1);
    let err = cat["mean_forgiven"].as_f64().unwrap();
    assert!(err < 0.1, "pose-to-pose error {err}");
    let o = isoscope(&args);
    assert!(String::from_utf8_lossy(&o.stdout).contains("2 from the cache"));
    // A cache kept elsewhere and an output folder that does not exist yet.
    let other = dir.path().join("other").join("out");
    let o = isoscope(&[
        "reproduce",
        "tosca",
        tosca.to_str().unwrap(),
        "--vertices",
        "400",
        "--cache",
        out.join("cache").to_str().unwrap(),
        "-o",
        other.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(other.join("results.json").is_file());
    let o = isoscope(&[
        "reproduce",
        "tosca",
        dir.path().join("nothing").to_str().unwrap(),
    ]);
    assert_ne!(o.status.code(), Some(0));
}

#[test]
fn options_come_from_the_library_a_config_file_and_flags_in_that_order() {
    let dir = tempfile::tempdir().unwrap();
    let print = |extra: &[&str]| {
        let mut args = vec![
            "correspond",
            "x.off",
            "y.off",
            "-o",
            "m.txt",
            "--print-config",
        ];
        args.extend_from_slice(extra);
        let out = isoscope(&args);
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        (
            out.status.code(),
            text,
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, defaults, err) = print(&[]);
    assert_eq!(code, Some(0), "{err}");
    let d: serde_json::Value = serde_json::from_str(&defaults).unwrap();
    assert_eq!(d["k0"], 10);
    assert_eq!(d["distances"]["anchors"], 64);
    let config = dir.path().join("options.json");
    std::fs::write(
        &config,
        r#"{"k0": 7, "local": {"anchors": 100}, "coverage": {"rounds": 0}}"#,
    )
    .unwrap();
    let c = config.to_str().unwrap();
    let (_, text, _) = print(&["--config", c, "--local-anchors", "300", "--no-ball-areas"]);
    let o: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(o["k0"], 7, "from the file");
    assert_eq!(o["local"]["anchors"], 300, "the flag wins");
    assert_eq!(
        o["local"]["nearest"], d["local"]["nearest"],
        "the rest stays default"
    );
    assert_eq!(o["coverage"]["rounds"], 0);
    assert_eq!(o["balls"]["score"], 0.0);
    // The symmetry's options have no correspondence fields: a file with one is refused.
    std::fs::write(&config, r#"{"distances": {"anchors": 8}}"#).unwrap();
    let out = isoscope(&[
        "symmetry",
        "x.off",
        "-o",
        "s.ply",
        "--config",
        c,
        "--print-config",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("options.json") && err.contains("unknown field `distances`"),
        "{err}"
    );
    let out = isoscope(&["symmetry", "x.off", "-o", "s.ply", "--anchors", "8"]);
    assert_eq!(out.status.code(), Some(2), "symmetry has no --anchors");
}

#[test]
fn a_52k_pair_runs_on_decimations_under_a_limit_its_matrices_would_exceed() {
    // Two 52,642-vertex creatures (rest pose and half bend, the same vertices: the identity is
    // the truth). Their two matrices need 21 GiB; under a 1.5 GB address-space limit the pair
    // runs on decimations and is lifted to every vertex, and the map is right.
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("map.txt");
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 1500000 && exec {} -q correspond builtin:creature:248 \
             builtin:creature:248:0.5 -o {} --gt identity --json",
            env!("CARGO_BIN_EXE_isoscope"),
            map.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["vertices_x"], 52642);
    let lifted = report["evaluation"]["mean_error"].as_f64().unwrap();
    let carried = report["multiresolution"]["evaluation_carried"]["mean_error"]
        .as_f64()
        .unwrap();
    assert!(
        lifted < 0.01 && lifted <= carried,
        "{lifted} vs carried {carried}"
    );
    assert_eq!(report["evaluation"]["within_quarter"], 1.0);
    let lines = std::fs::read_to_string(&map).unwrap().lines().count();
    assert_eq!(lines, 52642);
}

#[test]
fn a_spectrum_whose_matrix_will_not_fit_is_taken_by_nystrom_with_a_note() {
    // A 20k creature's matrix is 1.5 GiB: under a 1.2 GB address-space limit the spectrum comes
    // from landmark rows, said on stderr, instead of a refusal.
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("s.npz");
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 1200000 && exec {} spectrum builtin:creature:155 -k 6 -o {} --json",
            env!("CARGO_BIN_EXE_isoscope"),
            out_path.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("Nyström from 1000 landmark rows"), "{err}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["landmarks"], 1000);
    assert_eq!(report["values"].as_array().unwrap().len(), 6);
    assert!(report["values"][0].as_f64().unwrap() > 0.0);
    assert!(out_path.is_file());
}

#[test]
fn a_job_that_will_not_fit_is_refused_before_it_starts() {
    // Two 20k creatures on the full-matrix path (--multires-above 0): 1.5 GiB a matrix. Under a
    // 1.2 GiB address-space limit neither the pair nor one symmetry map fits: refused up front,
    // with the parts, the limit and what would fit, and nothing written.
    let dir = tempfile::tempdir().unwrap();
    let limited = |args: &str| {
        Command::new("sh")
            .arg("-c")
            .arg(format!(
                "ulimit -v 1200000 && exec {} {args}",
                env!("CARGO_BIN_EXE_isoscope")
            ))
            .output()
            .unwrap()
    };
    let map = dir.path().join("map.txt");
    let out = limited(&format!(
        "-q correspond builtin:creature:155 builtin:creature:155:0.5 -o {} --multires-above 0",
        map.display()
    ));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        !err.contains("panicked") && !err.contains("memory allocation"),
        "{err}"
    );
    for needle in [
        "the correspondence needs",
        "D_g of builtin:creature:155",
        "spectra and working set",
        "address-space limit",
        "decimate the meshes to about",
        "--multires-above",
    ] {
        assert!(err.contains(needle), "{needle:?} not in {err}");
    }
    assert!(!map.exists());
    let sym = dir.path().join("s.ply");
    let out = limited(&format!(
        "-q symmetry builtin:creature:155 -o {} --multires-above 0",
        sym.display()
    ));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("the symmetry map needs"),
        "{err}"
    );
    assert!(
        files_in(dir.path()).is_empty(),
        "{:?}",
        files_in(dir.path())
    );
}
