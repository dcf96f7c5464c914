//! The UI's look: its one font and its colours.

/// Messages about rejected values and halted runs.
pub const ERROR_COLOR: egui::Color32 = egui::Color32::from_rgb(200, 40, 30);

/// Messages about a setup that runs but will not run well.
pub const WARNING_COLOR: egui::Color32 = egui::Color32::from_rgb(190, 110, 0);

/// The app's one font: a subset of egui's Ubuntu Light (Latin, Greek, punctuation, arrows and
/// mathematical symbols; `fonts/subset.py` makes it, under the Ubuntu Font Licence in
/// `fonts/UFL.txt`). A quarter of the size of the full font, the largest item in the web module.
const FONT: &[u8] = include_bytes!("fonts/UbuntuLight-derivative-lagrange-lab.ttf");

/// Installs the app's font for proportional and monospace text alike. Every place that draws the
/// UI (window, page, offscreen `--ui`, UI tests) installs the same set.
pub fn install_fonts(ctx: &egui::Context) {
    let mut fonts = egui::FontDefinitions::empty();
    let name = "Ubuntu Light derivative lagrange-lab".to_string();
    fonts.font_data.insert(name.clone(), std::sync::Arc::new(egui::FontData::from_static(FONT)));
    for family in [egui::FontFamily::Proportional, egui::FontFamily::Monospace] {
        fonts.families.insert(family, vec![name.clone()]);
    }
    ctx.set_fonts(fonts);
}
