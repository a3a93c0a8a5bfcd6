//! Writing a drawn figure to disk as SVG (what plotters produced) or PNG (that same SVG
//! rasterised by resvg to 1440x810, so PNG and SVG always show the same figure).
use std::path::{Path, PathBuf};

use super::chart::{Chart, render_svg};
use super::{PlotError, font};

/// Output image format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ImageFormat {
    /// Scalable vector graphics (default): for papers and for diffing.
    #[default]
    Svg,
    /// Portable network graphics, 1440x810 pixels.
    Png,
}

impl ImageFormat {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            ImageFormat::Svg => "svg",
            ImageFormat::Png => "png",
        }
    }
}

/// Pixel scale of PNG output relative to the SVG's nominal 960x540 (-> 1440x810).
const PNG_SCALE: f32 = 1.5;

/// `dir/stem.ext` for `format`.
pub(crate) fn path_in(dir: &Path, stem: &str, format: ImageFormat) -> PathBuf {
    dir.join(format!("{stem}.{}", format.extension()))
}

/// Writes `svg` to `path` in `format`.
pub(crate) fn write(svg: &str, path: &Path, format: ImageFormat) -> Result<(), PlotError> {
    let bytes = match format {
        ImageFormat::Svg => svg.as_bytes().to_vec(),
        ImageFormat::Png => rasterise(svg)?,
    };
    std::fs::write(path, bytes).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        action: "write",
        source,
    })
}

/// Creates `dir` (and parents) if needed.
pub(crate) fn create_dir(dir: &Path) -> Result<(), PlotError> {
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.to_path_buf(),
        action: "create directory",
        source,
    })
}

/// The directory one command's figures go into, in one format, and the paths written so
/// far.
pub(crate) struct FigureDir<'a> {
    dir: &'a Path,
    format: ImageFormat,
    written: Vec<PathBuf>,
}

impl<'a> FigureDir<'a> {
    /// Creates `dir` (and parents) if needed.
    pub(crate) fn create(dir: &'a Path, format: ImageFormat) -> Result<Self, PlotError> {
        create_dir(dir)?;
        Ok(FigureDir {
            dir,
            format,
            written: Vec::new(),
        })
    }

    /// Renders `chart` into the file `stem` of the directory.
    pub(crate) fn emit(&mut self, stem: &str, chart: &Chart) -> Result<(), PlotError> {
        let path = path_in(self.dir, stem, self.format);
        write(&render_svg(chart)?, &path, self.format)?;
        self.written.push(path);
        Ok(())
    }

    /// The paths written, in order.
    pub(crate) fn written(self) -> Vec<PathBuf> {
        self.written
    }
}

fn rasterise(svg: &str) -> Result<Vec<u8>, PlotError> {
    use resvg::{tiny_skia, usvg};
    let options = usvg::Options {
        font_family: "DejaVu Sans".into(),
        fontdb: font::database(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &options).map_err(PlotError::render)?;
    let size = tree.size();
    let (w, h) = (
        (size.width() * PNG_SCALE).ceil() as u32,
        (size.height() * PNG_SCALE).ceil() as u32,
    );
    let mut pixmap = tiny_skia::Pixmap::new(w, h)
        .ok_or_else(|| PlotError::render(format!("cannot allocate a {w}x{h} image")))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(PNG_SCALE, PNG_SCALE),
        &mut pixmap.as_mut(),
    );
    pixmap.encode_png().map_err(PlotError::render)
}
