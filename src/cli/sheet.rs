//! `contact-sheet.png`: every job's preview in one grid, each with its name
//! underneath, in a built-in 5x7 bitmap font (printable ASCII; anything else
//! is drawn as `?`).
//!
//! Guarantees: deterministic (the same previews, names and statuses give
//! the same bytes); pictures of any size are shrunk by area averaging to fit
//! their cell, keeping their aspect; a job without a picture (failed,
//! missing, or a preview that cannot be read) gets a labelled grey or red
//! cell instead, so the grid's positions always follow the job list. Limits:
//! cells shrink from 200 to 64 pixels as the batch grows (the sheet stays
//! about 4096 pixels wide up to 4096 jobs, then grows wider); names longer
//! than a cell are cut and end in `..`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

/// Glyphs for ASCII 32 (space) to 126 (`~`): five columns each, bit 0 the
/// top row of seven.
#[rustfmt::skip]
const FONT: [[u8; 5]; 95] = [
    [0x00, 0x00, 0x00, 0x00, 0x00], [0x00, 0x00, 0x5F, 0x00, 0x00], [0x00, 0x07, 0x00, 0x07, 0x00],
    [0x14, 0x7F, 0x14, 0x7F, 0x14], [0x24, 0x2A, 0x7F, 0x2A, 0x12], [0x23, 0x13, 0x08, 0x64, 0x62],
    [0x36, 0x49, 0x55, 0x22, 0x50], [0x00, 0x05, 0x03, 0x00, 0x00], [0x00, 0x1C, 0x22, 0x41, 0x00],
    [0x00, 0x41, 0x22, 0x1C, 0x00], [0x08, 0x2A, 0x1C, 0x2A, 0x08], [0x08, 0x08, 0x3E, 0x08, 0x08],
    [0x00, 0x50, 0x30, 0x00, 0x00], [0x08, 0x08, 0x08, 0x08, 0x08], [0x00, 0x60, 0x60, 0x00, 0x00],
    [0x20, 0x10, 0x08, 0x04, 0x02], [0x3E, 0x51, 0x49, 0x45, 0x3E], [0x00, 0x42, 0x7F, 0x40, 0x00],
    [0x42, 0x61, 0x51, 0x49, 0x46], [0x21, 0x41, 0x45, 0x4B, 0x31], [0x18, 0x14, 0x12, 0x7F, 0x10],
    [0x27, 0x45, 0x45, 0x45, 0x39], [0x3C, 0x4A, 0x49, 0x49, 0x30], [0x01, 0x71, 0x09, 0x05, 0x03],
    [0x36, 0x49, 0x49, 0x49, 0x36], [0x06, 0x49, 0x49, 0x29, 0x1E], [0x00, 0x36, 0x36, 0x00, 0x00],
    [0x00, 0x56, 0x36, 0x00, 0x00], [0x08, 0x14, 0x22, 0x41, 0x00], [0x14, 0x14, 0x14, 0x14, 0x14],
    [0x00, 0x41, 0x22, 0x14, 0x08], [0x02, 0x01, 0x51, 0x09, 0x06], [0x32, 0x49, 0x79, 0x41, 0x3E],
    [0x7E, 0x11, 0x11, 0x11, 0x7E], [0x7F, 0x49, 0x49, 0x49, 0x36], [0x3E, 0x41, 0x41, 0x41, 0x22],
    [0x7F, 0x41, 0x41, 0x22, 0x1C], [0x7F, 0x49, 0x49, 0x49, 0x41], [0x7F, 0x09, 0x09, 0x09, 0x01],
    [0x3E, 0x41, 0x49, 0x49, 0x7A], [0x7F, 0x08, 0x08, 0x08, 0x7F], [0x00, 0x41, 0x7F, 0x41, 0x00],
    [0x20, 0x40, 0x41, 0x3F, 0x01], [0x7F, 0x08, 0x14, 0x22, 0x41], [0x7F, 0x40, 0x40, 0x40, 0x40],
    [0x7F, 0x02, 0x0C, 0x02, 0x7F], [0x7F, 0x04, 0x08, 0x10, 0x7F], [0x3E, 0x41, 0x41, 0x41, 0x3E],
    [0x7F, 0x09, 0x09, 0x09, 0x06], [0x3E, 0x41, 0x51, 0x21, 0x5E], [0x7F, 0x09, 0x19, 0x29, 0x46],
    [0x46, 0x49, 0x49, 0x49, 0x31], [0x01, 0x01, 0x7F, 0x01, 0x01], [0x3F, 0x40, 0x40, 0x40, 0x3F],
    [0x1F, 0x20, 0x40, 0x20, 0x1F], [0x3F, 0x40, 0x38, 0x40, 0x3F], [0x63, 0x14, 0x08, 0x14, 0x63],
    [0x07, 0x08, 0x70, 0x08, 0x07], [0x61, 0x51, 0x49, 0x45, 0x43], [0x00, 0x7F, 0x41, 0x41, 0x00],
    [0x02, 0x04, 0x08, 0x10, 0x20], [0x00, 0x41, 0x41, 0x7F, 0x00], [0x04, 0x02, 0x01, 0x02, 0x04],
    [0x40, 0x40, 0x40, 0x40, 0x40], [0x00, 0x01, 0x02, 0x04, 0x00], [0x20, 0x54, 0x54, 0x54, 0x78],
    [0x7F, 0x48, 0x44, 0x44, 0x38], [0x38, 0x44, 0x44, 0x44, 0x20], [0x38, 0x44, 0x44, 0x48, 0x7F],
    [0x38, 0x54, 0x54, 0x54, 0x18], [0x08, 0x7E, 0x09, 0x01, 0x02], [0x0C, 0x52, 0x52, 0x52, 0x3E],
    [0x7F, 0x08, 0x04, 0x04, 0x78], [0x00, 0x44, 0x7D, 0x40, 0x00], [0x20, 0x40, 0x44, 0x3D, 0x00],
    [0x7F, 0x10, 0x28, 0x44, 0x00], [0x00, 0x41, 0x7F, 0x40, 0x00], [0x7C, 0x04, 0x18, 0x04, 0x78],
    [0x7C, 0x08, 0x04, 0x04, 0x78], [0x38, 0x44, 0x44, 0x44, 0x38], [0x7C, 0x14, 0x14, 0x14, 0x08],
    [0x08, 0x14, 0x14, 0x18, 0x7C], [0x7C, 0x08, 0x04, 0x04, 0x08], [0x48, 0x54, 0x54, 0x54, 0x20],
    [0x04, 0x3F, 0x44, 0x40, 0x20], [0x3C, 0x40, 0x40, 0x20, 0x7C], [0x1C, 0x20, 0x40, 0x20, 0x1C],
    [0x3C, 0x40, 0x30, 0x40, 0x3C], [0x44, 0x28, 0x10, 0x28, 0x44], [0x0C, 0x50, 0x50, 0x50, 0x3C],
    [0x44, 0x64, 0x54, 0x4C, 0x44], [0x00, 0x08, 0x36, 0x41, 0x00], [0x00, 0x00, 0x7F, 0x00, 0x00],
    [0x00, 0x41, 0x36, 0x08, 0x00], [0x08, 0x04, 0x08, 0x10, 0x08],
];

/// The glyph for `c` (`?` for anything outside printable ASCII).
fn glyph(c: char) -> [u8; 5] {
    let k = c as u32;
    let k = if (32..127).contains(&k) {
        k
    } else {
        '?' as u32
    };
    FONT[(k - 32) as usize]
}

/// An RGB canvas.
pub struct Canvas {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// RGB bytes, rows from the top.
    pub rgb: Vec<u8>,
}

impl Canvas {
    /// A canvas filled with `colour`.
    pub fn new(width: u32, height: u32, colour: [u8; 3]) -> Self {
        let rgb = colour
            .iter()
            .copied()
            .cycle()
            .take(width as usize * height as usize * 3)
            .collect();
        Self { width, height, rgb }
    }

    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && x < i64::from(self.width) && y < i64::from(self.height) {
            let k = (y as usize * self.width as usize + x as usize) * 3;
            self.rgb[k..k + 3].copy_from_slice(&c);
        }
    }

    /// A filled rectangle.
    pub fn rect(&mut self, x: i64, y: i64, w: u32, h: u32, c: [u8; 3]) {
        for yy in y..y + i64::from(h) {
            for xx in x..x + i64::from(w) {
                self.put(xx, yy, c);
            }
        }
    }

    /// `text` with its top-left corner at (x, y), each font pixel `scale`
    /// pixels square, 6 x `scale` pixels per character.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: u32, c: [u8; 3]) {
        let s = i64::from(scale.max(1));
        for (i, ch) in text.chars().enumerate() {
            let g = glyph(ch);
            for (col, bits) in g.iter().enumerate() {
                for row in 0..7 {
                    if bits >> row & 1 == 1 {
                        let px = x + (i as i64 * 6 + col as i64) * s;
                        self.rect(px, y + row * s, s as u32, s as u32, c);
                    }
                }
            }
        }
    }

    /// `src` (w x h RGB) shrunk by area averaging to fit a `box_side`
    /// square, centred in it at (x, y).
    fn picture(&mut self, x: i64, y: i64, box_side: u32, src: &Canvas) {
        let scale = (f64::from(box_side) / f64::from(src.width.max(src.height))).min(1.0);
        let tw = ((f64::from(src.width) * scale).round() as u32).max(1);
        let th = ((f64::from(src.height) * scale).round() as u32).max(1);
        let ox = x + i64::from((box_side - tw.min(box_side)) / 2);
        let oy = y + i64::from((box_side - th.min(box_side)) / 2);
        let (sw, sh) = (src.width as usize, src.height as usize);
        for ty in 0..th as usize {
            let y0 = ty * sh / th as usize;
            let y1 = ((ty + 1) * sh / th as usize).max(y0 + 1);
            for tx in 0..tw as usize {
                let x0 = tx * sw / tw as usize;
                let x1 = ((tx + 1) * sw / tw as usize).max(x0 + 1);
                let mut sum = [0u64; 3];
                for sy in y0..y1 {
                    for sx in x0..x1 {
                        let k = (sy * sw + sx) * 3;
                        for (c, total) in sum.iter_mut().enumerate() {
                            *total += u64::from(src.rgb[k + c]);
                        }
                    }
                }
                let n = ((y1 - y0) * (x1 - x0)) as u64;
                let px = sum.map(|v| ((v + n / 2) / n) as u8);
                self.put(ox + tx as i64, oy + ty as i64, px);
            }
        }
    }
}

/// Reads a PNG of any colour type as RGB (alpha over white).
///
/// # Errors
/// Unreadable file, not a PNG, or more than 64 million pixels.
pub fn read_png(path: &Path) -> Result<Canvas> {
    let file = std::fs::File::open(path).with_context(|| format!("reading {}", path.display()))?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = dec
        .read_info()
        .with_context(|| format!("{}: not a readable PNG", path.display()))?;
    let (w, h) = (reader.info().width, reader.info().height);
    if u64::from(w) * u64::from(h) > 64 << 20 {
        bail!(
            "{}: {w} x {h} pixels is too large a preview",
            path.display()
        );
    }
    let size = reader
        .output_buffer_size()
        .with_context(|| format!("{}: picture too large", path.display()))?;
    let mut buf = vec![0; size];
    let info = reader
        .next_frame(&mut buf)
        .with_context(|| format!("{}: not a readable PNG", path.display()))?;
    let channels = info.color_type.samples();
    let mut rgb = Vec::with_capacity(w as usize * h as usize * 3);
    for y in 0..h as usize {
        let row = &buf[y * info.line_size..];
        for x in 0..w as usize {
            let p = &row[x * channels..(x + 1) * channels];
            let (c, a) = match channels {
                1 => ([p[0]; 3], 255),
                2 => ([p[0]; 3], p[1]),
                3 => ([p[0], p[1], p[2]], 255),
                _ => ([p[0], p[1], p[2]], p[3]),
            };
            let a = u32::from(a);
            rgb.extend(c.map(|v| ((u32::from(v) * a + 255 * (255 - a) + 127) / 255) as u8));
        }
    }
    Ok(Canvas {
        width: w,
        height: h,
        rgb,
    })
}

/// What a cell shows.
pub enum Cell {
    /// A job's preview picture.
    Picture(PathBuf),
    /// A job whose preview is stale: the picture, marked.
    Stale(PathBuf),
    /// A label instead of a picture (`FAILED`, `MISSING`, `NO PREVIEW`).
    Label(&'static str, [u8; 3]),
}

const BACKGROUND: [u8; 3] = [246, 244, 240];
const INK: [u8; 3] = [30, 30, 34];

/// Cuts `name` to `max` characters, ending in `..` when cut.
fn fit(name: &str, max: usize) -> String {
    if name.chars().count() <= max {
        name.to_string()
    } else {
        let keep = max.saturating_sub(2);
        name.chars()
            .take(keep)
            .chain("..".chars())
            .take(max)
            .collect()
    }
}

/// The contact sheet of `cells` (name, cell) in order, left to right and
/// top to bottom, as PNG bytes.
///
/// # Errors
/// Only the PNG encoder's; a picture that cannot be read becomes a
/// `NO PREVIEW` cell.
pub fn contact_sheet(cells: &[(String, Cell)]) -> Result<Vec<u8>> {
    let n = cells.len().max(1);
    let cols = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    let side = (4096 / cols as u32).clamp(64, 200);
    let scale = if side >= 128 { 2 } else { 1 };
    let label = 7 * scale + 8;
    let gap = 6;
    let width = cols as u32 * (side + gap) + gap;
    let height = rows as u32 * (side + label + gap) + gap;
    let mut sheet = Canvas::new(width, height, BACKGROUND);
    for (k, (name, cell)) in cells.iter().enumerate() {
        let x = i64::from(gap + (k % cols) as u32 * (side + gap));
        let y = i64::from(gap + (k / cols) as u32 * (side + label + gap));
        sheet.rect(x, y, side, side, [255, 255, 255]);
        let picture = match cell {
            Cell::Picture(p) | Cell::Stale(p) => read_png(p).ok(),
            Cell::Label(..) => None,
        };
        match (cell, &picture) {
            (_, Some(pic)) => sheet.picture(x, y, side, pic),
            (Cell::Label(text, colour), None) => labelled(&mut sheet, x, y, side, text, *colour),
            (_, None) => labelled(&mut sheet, x, y, side, "NO PREVIEW", [200, 200, 200]),
        }
        if matches!(cell, Cell::Stale(_)) {
            sheet.rect(x, y, side, 7 * scale + 4, [240, 160, 40]);
            sheet.text(x + 2, y + 2, "STALE", scale, INK);
        }
        let max = ((side - 4) / (6 * scale)) as usize;
        sheet.text(x + 2, y + i64::from(side) + 4, &fit(name, max), scale, INK);
    }
    Ok(futurist::render::encode_png(width, height, &sheet.rgb)?)
}

/// A coloured cell with `text` centred.
fn labelled(sheet: &mut Canvas, x: i64, y: i64, side: u32, text: &str, colour: [u8; 3]) {
    sheet.rect(x, y, side, side, colour);
    let scale = if side >= 128 { 2 } else { 1 };
    let w = text.chars().count() as i64 * 6 * i64::from(scale);
    let tx = x + (i64::from(side) - w) / 2;
    let ty = y + (i64::from(side) - 7 * i64::from(scale)) / 2;
    sheet.text(tx, ty, text, scale, INK);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_printable_glyph_but_space_has_ink_and_text_is_drawn_where_asked() {
        for c in '!'..='~' {
            assert!(glyph(c).iter().any(|&b| b != 0), "{c:?} is blank");
            assert!(glyph(c).iter().all(|&b| b < 0x80), "{c:?} is taller than 7");
        }
        assert_eq!(glyph('é'), glyph('?'));
        let mut c = Canvas::new(20, 10, [255; 3]);
        c.text(1, 1, "I", 1, [0; 3]);
        // 'I' is a vertical bar in column 2 with serifs at the top and bottom.
        let dark = |x: usize, y: usize| c.rgb[(y * 20 + x) * 3] == 0;
        assert!((1..8).all(|y| dark(3, y)));
        assert!(dark(2, 1) && dark(4, 7) && !dark(2, 4) && !dark(9, 4));
        assert_eq!(fit("abcdefgh", 5), "abc..");
        assert_eq!(fit("abc", 5), "abc");
    }

    #[test]
    fn pictures_shrink_by_averaging_and_keep_their_aspect() {
        let mut src = Canvas::new(4, 2, [0; 3]);
        src.rect(0, 0, 2, 2, [200, 100, 0]);
        let mut dst = Canvas::new(2, 2, [9; 3]);
        dst.picture(0, 0, 2, &src);
        // 4 x 2 into a 2-pixel box: 2 x 1, centred vertically (row 0).
        assert_eq!(&dst.rgb[0..6], &[200, 100, 0, 0, 0, 0]);
        assert_eq!(&dst.rgb[6..12], &[9; 6]);
    }
}
