//! Every WGSL file in `shaders/` parses and validates with naga (no device needed).

use std::path::Path;

#[test]
fn every_wgsl_file_parses_and_validates() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shaders");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "wgsl"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no .wgsl file in {}", dir.display());
    for path in files {
        let src = std::fs::read_to_string(&path).unwrap();
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            // The lanes and sweep kernels use subgroup operations (the engine runs them only where
            // the device has them).
            naga::valid::Capabilities::default() | naga::valid::Capabilities::SUBGROUP,
        );
        validator
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&src)));
        assert!(
            !module.entry_points.is_empty(),
            "{}: no entry point",
            path.display()
        );
    }
}

#[test]
fn the_engine_embeds_the_files_in_shaders() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shaders");
    for (file, embedded) in [
        ("fim.wgsl", isoscope_gpu::fim::FIM_WGSL),
        ("fim_lanes.wgsl", isoscope_gpu::fim::FIM_LANES_WGSL),
        ("fim_sweep.wgsl", isoscope_gpu::fim::FIM_SWEEP_WGSL),
    ] {
        assert_eq!(
            std::fs::read_to_string(dir.join(file)).unwrap(),
            embedded,
            "{file}"
        );
    }
}
