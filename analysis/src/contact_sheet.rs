//! The contact sheet compositor: tiles laid out in a grid of cells, a label above every tile,
//! written as one PNG. The shape cube's sheet (every model seen along three axes) and the
//! study's (renders with every method's estimate) are both made by it; what goes in a tile is
//! theirs.
//!
//! Geometry, for `columns` cells a row, `n` tiles a cell, tile size `t`, label strip `l` and
//! gap `g`: a cell is `n·t + g` wide and `t + l + g/2` high; cell `(cx, cy)` starts at
//! `(g + cx·(n·t + g), g/2 + cy·(t + l + g/2))`, its `k`-th tile at `x0 + k·t` below the label
//! strip, the tile's label `(4, 3)` px inside the strip; the canvas adds `g` right and below.

use std::path::Path;

use image::{Rgb, RgbImage};
use plotters::prelude::*;

use crate::error::{AnalysisError, Result};

/// How the cells of a sheet are laid out and lettered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SheetLayout {
    /// Tile size in pixels (tiles are square).
    pub tile: u32,
    /// Cells in a row of the sheet.
    pub columns: u32,
    /// Space between cells (and around the sheet), pixels.
    pub gap: u32,
    /// Height of the label strip above each row of tiles, pixels.
    pub label_height: u32,
    /// Label font size, pixels.
    pub font_px: u32,
    /// Colour of the sheet behind the tiles.
    pub background: Rgb<u8>,
    /// Colour of the labels.
    pub ink: Rgb<u8>,
}

impl SheetLayout {
    /// Light tiles on a dark sheet, a cell's label in white (the shape cube's sheet of
    /// renders without estimates): 8-px gaps, 13-px labels.
    pub fn dark(tile: u32, columns: u32) -> Self {
        Self {
            tile,
            columns,
            gap: 8,
            label_height: 18,
            font_px: 13,
            background: Rgb([12, 12, 12]),
            ink: Rgb([255, 255, 255]),
        }
    }

    /// Tiles edge to edge on white, labels in black (the study's sheet of renders with
    /// estimates): 14-px labels in a 22-px strip.
    pub fn light(tile: u32, columns: u32) -> Self {
        Self {
            gap: 0,
            label_height: 22,
            font_px: 14,
            background: Rgb([255, 255, 255]),
            ink: Rgb([0, 0, 0]),
            ..Self::dark(tile, columns)
        }
    }
}

/// One tile of a cell: its label (may be empty) and its pixels (`None`: left as background, as
/// for an image that could not be read).
pub type SheetTile = (String, Option<RgbImage>);

/// Lays out `cells` (each a row of tiles) by `layout`; at least one row, even with no cells.
pub fn compose(
    layout: &SheetLayout,
    cells: &[Vec<SheetTile>],
) -> std::result::Result<RgbImage, String> {
    let SheetLayout {
        tile,
        columns,
        gap,
        label_height,
        ..
    } = *layout;
    let per_cell = cells.iter().map(Vec::len).max().unwrap_or(1).max(1) as u32;
    let cell_w = per_cell * tile + gap;
    let cell_h = tile + label_height + gap / 2;
    let rows = (cells.len() as u32).div_ceil(columns.max(1)).max(1);
    let origin = |n: usize| {
        let (cx, cy) = (n as u32 % columns, n as u32 / columns);
        (gap + cx * cell_w, gap / 2 + cy * cell_h)
    };
    let mut sheet = RgbImage::from_pixel(
        columns * cell_w + gap,
        rows * cell_h + gap,
        layout.background,
    );
    for (n, cell) in cells.iter().enumerate() {
        let (x0, y0) = origin(n);
        for (k, (_, pixels)) in cell.iter().enumerate() {
            if let Some(pixels) = pixels {
                let x = x0 + k as u32 * tile;
                image::imageops::replace(&mut sheet, pixels, x as i64, (y0 + label_height) as i64);
            }
        }
    }
    // Labels: drawn with plotters over the finished bitmap.
    crate::figure::register();
    let (w, h) = sheet.dimensions();
    let mut buf = sheet.into_raw();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let Rgb([r, g, b]) = layout.ink;
        let style = (crate::figure::FAMILY, layout.font_px)
            .into_font()
            .color(&RGBColor(r, g, b));
        for (n, cell) in cells.iter().enumerate() {
            let (x0, y0) = origin(n);
            for (k, (label, _)) in cell.iter().enumerate() {
                if label.is_empty() {
                    continue;
                }
                let at = ((x0 + k as u32 * tile) as i32 + 4, y0 as i32 + 3);
                root.draw(&Text::new(label.as_str(), at, &style))
                    .map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(RgbImage::from_raw(w, h, buf).expect("the buffer keeps its size"))
}

/// Composes `cells` by `layout` and writes the sheet to `path` as PNG, atomically.
pub fn write(path: &Path, layout: &SheetLayout, cells: &[Vec<SheetTile>]) -> Result<()> {
    let sheet = compose(layout, cells).map_err(|message| AnalysisError::Output {
        path: path.to_owned(),
        message,
    })?;
    crate::atomic_write::png(path, &sheet)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_land_where_the_layout_says() {
        let layout = SheetLayout {
            gap: 4,
            label_height: 6,
            font_px: 5,
            ..SheetLayout::dark(10, 2)
        };
        let red = RgbImage::from_pixel(10, 10, Rgb([255, 0, 0]));
        let cells = vec![
            vec![(String::new(), Some(red.clone())), (String::new(), None)],
            vec![(String::new(), None), (String::new(), Some(red.clone()))],
            vec![(String::new(), Some(red))],
        ];
        let sheet = compose(&layout, &cells).unwrap();
        // Two tiles a cell: cells 24 wide, 18 high; two rows.
        assert_eq!(sheet.dimensions(), (2 * 24 + 4, 2 * 18 + 4));
        let red_at = |x, y| *sheet.get_pixel(x, y) == Rgb([255, 0, 0]);
        assert!(red_at(4, 2 + 6) && red_at(13, 2 + 15));
        assert!(!red_at(14, 2 + 6), "the empty tile stays background");
        assert!(red_at(4 + 24 + 10, 2 + 6));
        assert!(red_at(4, 2 + 18 + 6) && !red_at(4 + 24, 2 + 18 + 6));
    }

    #[test]
    fn labels_are_drawn_in_their_strip() {
        let layout = SheetLayout {
            gap: 0,
            label_height: 16,
            font_px: 12,
            ..SheetLayout::dark(40, 1)
        };
        let sheet = compose(&layout, &[vec![("1-5-5".into(), None)]]).unwrap();
        let inked =
            |y0: u32, y1: u32| (y0..y1).any(|y| (0..40).any(|x| sheet.get_pixel(x, y).0[0] > 128));
        assert!(inked(0, 16) && !inked(16, 56));
    }
}
