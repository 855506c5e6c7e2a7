//! Colormaps for per-vertex scalars: viridis (sequential), a blue–white–red diverging map (for
//! signed fields such as eigenvectors, centred at zero) and a ten-colour categorical one (masks).

/// A colormap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Colormap {
    /// Perceptually uniform sequential map (matplotlib's viridis).
    #[default]
    Viridis,
    /// Blue–white–red (Moreland's cool–warm): for signed values, white at the centre.
    Diverging,
    /// Ten distinct colours (tab10) indexed by the rounded value: for masks and labels.
    Categorical,
}

impl Colormap {
    /// All maps, for menus.
    pub const ALL: [Colormap; 3] = [
        Colormap::Viridis,
        Colormap::Diverging,
        Colormap::Categorical,
    ];

    /// Its name in menus and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Colormap::Viridis => "viridis",
            Colormap::Diverging => "diverging",
            Colormap::Categorical => "categorical",
        }
    }

    /// The map named `name` (as [`Colormap::name`] spells it).
    pub fn from_name(name: &str) -> Option<Colormap> {
        Colormap::ALL.into_iter().find(|c| c.name() == name)
    }

    /// Whether values index colours instead of being normalised into a range.
    pub fn is_categorical(self) -> bool {
        self == Colormap::Categorical
    }

    /// The colour at `t` in [0, 1] (continuous maps) or of label `t` (categorical), sRGB bytes.
    pub fn color(self, t: f32) -> [u8; 3] {
        match self {
            Colormap::Viridis => interpolate(&VIRIDIS, t),
            Colormap::Diverging => interpolate(&COOL_WARM, t),
            Colormap::Categorical => TAB10[(t.round().max(0.0) as usize) % TAB10.len()],
        }
    }

    /// The 256-entry lookup table the shader reads (RGBA8, sRGB). Categorical: the ten colours
    /// in the first ten entries.
    pub fn lut(self) -> Vec<[u8; 4]> {
        (0..256)
            .map(|i| {
                let c = match self {
                    Colormap::Categorical => TAB10[i % TAB10.len()],
                    _ => self.color(i as f32 / 255.0),
                };
                [c[0], c[1], c[2], 255]
            })
            .collect()
    }
}

/// Piecewise-linear interpolation between evenly spaced control colours.
fn interpolate(stops: &[[u8; 3]], t: f32) -> [u8; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (stops.len() - 1) as f32;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f32;
    let (a, b) = (stops[i], stops[i + 1]);
    std::array::from_fn(|c| (a[c] as f32 + (b[c] as f32 - a[c] as f32) * f).round() as u8)
}

/// viridis at 0, 1/8, …, 1.
const VIRIDIS: [[u8; 3]; 9] = [
    [68, 1, 84],
    [71, 44, 122],
    [59, 81, 139],
    [44, 113, 142],
    [33, 144, 141],
    [39, 173, 129],
    [92, 200, 99],
    [170, 220, 50],
    [253, 231, 37],
];

/// Moreland's cool–warm at 0, 1/8, …, 1 (white-ish at the centre).
const COOL_WARM: [[u8; 3]; 9] = [
    [59, 76, 192],
    [98, 130, 234],
    [141, 176, 254],
    [184, 208, 249],
    [221, 221, 221],
    [245, 196, 173],
    [244, 154, 123],
    [222, 96, 77],
    [180, 4, 38],
];

/// Matplotlib's tab10 with grey first, so that a 0/1 mask reads grey (outside) / blue (inside).
const TAB10: [[u8; 3]; 10] = [
    [199, 199, 199],
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [188, 189, 34],
    [23, 190, 207],
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_and_centre() {
        assert_eq!(Colormap::Viridis.color(0.0), VIRIDIS[0]);
        assert_eq!(Colormap::Viridis.color(1.0), VIRIDIS[8]);
        assert_eq!(Colormap::Diverging.color(0.5), [221, 221, 221]);
        assert_eq!(Colormap::Categorical.color(1.0), TAB10[1]);
        assert_eq!(Colormap::Categorical.color(11.0), TAB10[1]);
        assert_eq!(Colormap::Viridis.lut().len(), 256);
        assert_eq!(Colormap::from_name("diverging"), Some(Colormap::Diverging));
    }
}
