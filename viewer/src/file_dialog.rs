//! A small file browser inside the UI (no system dialog dependency): a folder path, its
//! subfolders and the files of the kinds the viewer opens.

use std::path::{Path, PathBuf};

/// What the chosen file is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    /// A mesh (X, or Y when X is loaded).
    Mesh,
    /// Fields for a loaded mesh.
    Fields,
    /// A cached distance matrix.
    Distances,
}

impl Purpose {
    fn extensions(self) -> &'static [&'static str] {
        match self {
            Purpose::Mesh => &["off", "obj", "ply", "gltf", "glb"],
            Purpose::Fields => &["npz", "ply"],
            Purpose::Distances => &["npy"],
        }
    }

    fn title(self) -> &'static str {
        match self {
            Purpose::Mesh => "Open mesh",
            Purpose::Fields => "Open fields",
            Purpose::Distances => "Open distance matrix",
        }
    }
}

/// The browser's state.
#[derive(Debug, Clone)]
pub struct FileDialog {
    /// What it opens.
    pub purpose: Purpose,
    /// The folder shown.
    pub dir: PathBuf,
    typed: String,
}

impl FileDialog {
    /// A browser starting in the current folder.
    pub fn new(purpose: Purpose) -> Self {
        let dir = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("/"));
        FileDialog {
            purpose,
            typed: dir.display().to_string(),
            dir,
        }
    }

    /// Draws the window; returns the chosen file, and false in `.1` when it was closed.
    pub fn show(&mut self, ctx: &egui::Context) -> (Option<PathBuf>, bool) {
        let mut open = true;
        let mut chosen = None;
        egui::Window::new(self.purpose.title())
            .open(&mut open)
            .default_size([420.0, 360.0])
            .show(ctx, |ui| {
                ui.horizontal(|ui| {
                    if ui.button("⬆").on_hover_text("parent folder").clicked()
                        && let Some(p) = self.dir.parent()
                    {
                        self.go(p.to_path_buf());
                    }
                    let r = ui.text_edit_singleline(&mut self.typed);
                    if r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                        let p = PathBuf::from(self.typed.trim());
                        if p.is_dir() {
                            self.go(p);
                        } else {
                            chosen = Some(p);
                        }
                    }
                });
                ui.separator();
                egui::ScrollArea::vertical().show(ui, |ui| {
                    let (dirs, files) = listing(&self.dir, self.purpose.extensions());
                    for d in dirs {
                        let name = d
                            .file_name()
                            .map(|s| s.to_string_lossy().into_owned())
                            .unwrap_or_default();
                        if ui.selectable_label(false, format!("📁 {name}")).clicked() {
                            self.go(d);
                        }
                    }
                    for f in files {
                        let name = f
                            .file_name()
                            .map(|s| s.to_string_lossy().into_owned())
                            .unwrap_or_default();
                        if ui.selectable_label(false, name).clicked() {
                            chosen = Some(f);
                        }
                    }
                });
            });
        let keep = open && chosen.is_none();
        (chosen, keep)
    }

    fn go(&mut self, dir: PathBuf) {
        self.typed = dir.display().to_string();
        self.dir = dir;
    }
}

/// Subfolders and matching files of `dir`, sorted by name (hidden entries left out).
fn listing(dir: &Path, extensions: &[&str]) -> (Vec<PathBuf>, Vec<PathBuf>) {
    let mut dirs = Vec::new();
    let mut files = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
            {
                continue;
            }
            if p.is_dir() {
                dirs.push(p);
            } else if p
                .extension()
                .and_then(|x| x.to_str())
                .is_some_and(|x| extensions.contains(&x.to_ascii_lowercase().as_str()))
            {
                files.push(p);
            }
        }
    }
    dirs.sort();
    files.sort();
    (dirs, files)
}
