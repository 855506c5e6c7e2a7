//! `isoscope view …`: starts the desktop viewer (`isoscope-viewer`, found beside this binary or
//! on PATH) with the same arguments.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::Command;

use anyhow::{Result, bail};

/// Arguments of `isoscope view`: passed to `isoscope-viewer` unchanged (see `isoscope-viewer --help`).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// MESH [MESH2] [--fields F.npz|F.ply] [--distances D.npy] [--gt identity|A.vts,B.vts] …
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    args: Vec<OsString>,
}

/// The viewer binary: beside the running `isoscope`, else the first on PATH.
fn viewer_binary() -> Option<PathBuf> {
    let name = format!("isoscope-viewer{}", std::env::consts::EXE_SUFFIX);
    let beside = std::env::current_exe().ok()?.parent()?.join(&name);
    if beside.is_file() {
        return Some(beside);
    }
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|d| d.join(&name))
        .find(|p| p.is_file())
}

/// Runs `isoscope view`: waits for the viewer and fails with its exit status.
pub fn run(args: Args) -> Result<()> {
    let Some(bin) = viewer_binary() else {
        bail!(
            "isoscope-viewer is not beside this binary nor on PATH: build it with \
             `cargo build --release -p isoscope-viewer`"
        );
    };
    let status = Command::new(&bin)
        .args(&args.args)
        .status()
        .map_err(|e| anyhow::anyhow!("{}: cannot start ({e})", bin.display()))?;
    if !status.success() {
        bail!("the viewer exited with {status}");
    }
    Ok(())
}
