//! A small log-log line plot drawn pixel by pixel (axes, decade grid, lines, markers and
//! labels in a built-in 5x7 bitmap font) and encoded as PNG with the `image` crate.

use image::{ImageEncoder, Rgb, RgbImage};

/// Marker drawn at each point of a series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Square,
}

#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub color: [u8; 3],
    pub marker: Marker,
    /// (x, y, filled): hollow markers flag points measured differently (see the caption).
    pub points: Vec<(f64, f64, bool)>,
}

pub struct Plot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Lines of small text under the plot.
    pub notes: Vec<String>,
    pub width: u32,
    pub height: u32,
}

const WHITE: [u8; 3] = [255, 255, 255];
const BLACK: [u8; 3] = [0, 0, 0];
const GRID: [u8; 3] = [215, 215, 215];
const MINOR: [u8; 3] = [238, 238, 238];
const TEXT: [u8; 3] = [40, 40, 40];

struct Canvas {
    img: RgbImage,
}

impl Canvas {
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.img.width() && (y as u32) < self.img.height() {
            self.img.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }

    fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: [u8; 3]) {
        for y in y0.min(y1)..=y0.max(y1) {
            for x in x0.min(x1)..=x0.max(x1) {
                self.put(x, y, c);
            }
        }
    }

    /// A line of the given width (a square brush stepped along it).
    fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, width: i64, c: [u8; 3]) {
        let steps = ((x1 - x0).abs().max((y1 - y0).abs()) * 2.0).ceil().max(1.0) as usize;
        let r0 = (width - 1) / 2;
        let r1 = width / 2;
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            let x = (x0 + (x1 - x0) * t).round() as i64;
            let y = (y0 + (y1 - y0) * t).round() as i64;
            self.rect(x - r0, y - r0, x + r1, y + r1, c);
        }
    }

    fn marker(&mut self, x: f64, y: f64, m: Marker, filled: bool, c: [u8; 3]) {
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        let r = 5i64;
        for dy in -r..=r {
            for dx in -r..=r {
                let d2 = dx * dx + dy * dy;
                let (inside, edge) = match m {
                    Marker::Circle => (d2 <= r * r, d2 >= (r - 2) * (r - 2)),
                    Marker::Square => (true, dx.abs() >= r - 1 || dy.abs() >= r - 1),
                };
                if inside {
                    self.put(cx + dx, cy + dy, if filled || edge { c } else { WHITE });
                }
            }
        }
    }

    /// Text with its top-left corner at (x, y), `scale` pixels per font pixel.
    fn text(&mut self, x: i64, y: i64, s: &str, scale: i64, c: [u8; 3]) {
        for (i, ch) in s.chars().enumerate() {
            let g = glyph(ch);
            let ox = x + i as i64 * 6 * scale;
            // Letters with a descender sit one font row lower.
            let oy = y + if matches!(ch, 'g' | 'j' | 'p' | 'q' | 'y' | ',') {
                scale
            } else {
                0
            };
            for (row, bits) in g.iter().enumerate() {
                for col in 0..5 {
                    if bits & (0b10000 >> col) != 0 {
                        let px = ox + col * scale;
                        let py = oy + row as i64 * scale;
                        self.rect(px, py, px + scale - 1, py + scale - 1, c);
                    }
                }
            }
        }
    }
}

/// Width in pixels of `s` drawn at `scale`.
fn text_width(s: &str, scale: i64) -> i64 {
    (s.chars().count() as i64 * 6 - 1).max(0) * scale
}

/// 10^k as a short label: 1, 10, 100, 1k ... 100k, 1M ... 1G.
fn decade_label(k: i32) -> String {
    let suffix = [(9, "G"), (6, "M"), (3, "k"), (0, "")];
    if k < 0 {
        return format!("1e{k}");
    }
    for (e, s) in suffix {
        if k >= e {
            return format!("{}{s}", 10u64.pow((k - e) as u32));
        }
    }
    unreachable!("k >= 0 matches e = 0")
}

impl Plot {
    pub fn render(&self) -> RgbImage {
        let (w, h) = (self.width.max(200) as i64, self.height.max(150) as i64);
        let mut cv = Canvas {
            img: RgbImage::from_pixel(w as u32, h as u32, Rgb(WHITE)),
        };
        let notes_h = 20 * self.notes.len() as i64;
        let (left, right, top, bottom) = (80i64, w - 30, 60i64, h - 70 - notes_h);

        let (kx0, kx1, ky0, ky1) = self.decades();
        let sx = |lx: f64| left as f64 + (lx - kx0 as f64) / (kx1 - kx0) as f64 * (right - left) as f64;
        let sy = |ly: f64| bottom as f64 - (ly - ky0 as f64) / (ky1 - ky0) as f64 * (bottom - top) as f64;

        // Minor grid (2..9 x each decade), then decades, then the axes.
        for k in kx0..kx1 {
            for m in 2..10 {
                let x = sx(k as f64 + (m as f64).log10());
                cv.line(x, top as f64, x, bottom as f64, 1, MINOR);
            }
        }
        for k in ky0..ky1 {
            for m in 2..10 {
                let y = sy(k as f64 + (m as f64).log10());
                cv.line(left as f64, y, right as f64, y, 1, MINOR);
            }
        }
        for k in kx0..=kx1 {
            let x = sx(k as f64);
            cv.line(x, top as f64, x, bottom as f64, 1, GRID);
            let l = decade_label(k);
            cv.text(x as i64 - text_width(&l, 2) / 2, bottom + 10, &l, 2, TEXT);
        }
        for k in ky0..=ky1 {
            let y = sy(k as f64);
            cv.line(left as f64, y, right as f64, y, 1, GRID);
            let l = decade_label(k);
            cv.text(left - 10 - text_width(&l, 2), y as i64 - 7, &l, 2, TEXT);
        }
        cv.line(left as f64, top as f64, left as f64, bottom as f64, 2, BLACK);
        cv.line(left as f64, bottom as f64, right as f64, bottom as f64, 2, BLACK);

        // Series: lines, then markers on top.
        for s in &self.series {
            let p: Vec<(f64, f64, bool)> = s
                .points
                .iter()
                .filter(|p| p.0 > 0.0 && p.1 > 0.0)
                .map(|p| (sx(p.0.log10()), sy(p.1.log10()), p.2))
                .collect();
            for w in p.windows(2) {
                cv.line(w[0].0, w[0].1, w[1].0, w[1].1, 3, s.color);
            }
            for &(x, y, filled) in &p {
                cv.marker(x, y, s.marker, filled, s.color);
            }
        }

        // Labels, legend, notes.
        cv.text(left, 14, &self.title, 2, BLACK);
        cv.text(left, top - 20, &self.y_label, 2, TEXT);
        let xl = &self.x_label;
        cv.text((left + right) / 2 - text_width(xl, 2) / 2, bottom + 36, xl, 2, TEXT);
        self.legend(&mut cv, left + 16, top + 14);
        for (i, n) in self.notes.iter().enumerate() {
            cv.text(left, bottom + 64 + 20 * i as i64, n, 2, TEXT);
        }
        cv.img
    }

    /// The decades the axes span, (x from, x to, y from, y to) as powers of ten: the
    /// bounding box of the points' logarithms, widened to whole decades (at least one).
    fn decades(&self) -> (i32, i32, i32, i32) {
        let pts = || {
            self.series
                .iter()
                .flat_map(|s| s.points.iter())
                .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        };
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in pts() {
            x0 = x0.min(p.0.log10());
            x1 = x1.max(p.0.log10());
            y0 = y0.min(p.1.log10());
            y1 = y1.max(p.1.log10());
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let (kx0, mut kx1) = (x0.floor() as i32, x1.ceil() as i32);
        let (ky0, mut ky1) = (y0.floor() as i32, y1.ceil() as i32);
        if kx1 == kx0 {
            kx1 += 1;
        }
        if ky1 == ky0 {
            ky1 += 1;
        }
        (kx0, kx1, ky0, ky1)
    }

    /// The legend box with its top-left entry at (lx, ly): a line and a marker per series.
    fn legend(&self, cv: &mut Canvas, lx: i64, mut ly: i64) {
        let legend_w = self.series.iter().map(|s| text_width(&s.label, 2)).max().unwrap_or(0) + 60;
        cv.rect(
            lx - 8,
            ly - 8,
            lx + legend_w,
            ly + 22 * self.series.len() as i64 - 4,
            WHITE,
        );
        for s in &self.series {
            cv.line(
                lx as f64,
                (ly + 6) as f64,
                (lx + 36) as f64,
                (ly + 6) as f64,
                3,
                s.color,
            );
            cv.marker((lx + 18) as f64, (ly + 6) as f64, s.marker, true, s.color);
            cv.text(lx + 46, ly, &s.label, 2, TEXT);
            ly += 22;
        }
    }
}

/// The plot as PNG bytes.
pub fn encode_png(img: &RgbImage) -> Result<Vec<u8>, String> {
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf)
        .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
        .map_err(|e| format!("PNG encoding failed: {e}"))?;
    Ok(buf)
}

/// The 5x7 bitmap of a character (MSB = left column); unknown characters are a box.
fn glyph(c: char) -> [u8; 7] {
    match c {
        ' ' => [0; 7],
        '0' => [0b01110, 0b10001, 0b10011, 0b10101, 0b11001, 0b10001, 0b01110],
        '1' => [0b00100, 0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110],
        '2' => [0b01110, 0b10001, 0b00001, 0b00010, 0b00100, 0b01000, 0b11111],
        '3' => [0b11111, 0b00010, 0b00100, 0b00010, 0b00001, 0b10001, 0b01110],
        '4' => [0b00010, 0b00110, 0b01010, 0b10010, 0b11111, 0b00010, 0b00010],
        '5' => [0b11111, 0b10000, 0b11110, 0b00001, 0b00001, 0b10001, 0b01110],
        '6' => [0b00110, 0b01000, 0b10000, 0b11110, 0b10001, 0b10001, 0b01110],
        '7' => [0b11111, 0b00001, 0b00010, 0b00100, 0b01000, 0b01000, 0b01000],
        '8' => [0b01110, 0b10001, 0b10001, 0b01110, 0b10001, 0b10001, 0b01110],
        '9' => [0b01110, 0b10001, 0b10001, 0b01111, 0b00001, 0b00010, 0b01100],
        'a' => [0b00000, 0b00000, 0b01110, 0b00001, 0b01111, 0b10001, 0b01111],
        'b' => [0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b11110],
        'c' => [0b00000, 0b00000, 0b01110, 0b10000, 0b10000, 0b10001, 0b01110],
        'd' => [0b00001, 0b00001, 0b01101, 0b10011, 0b10001, 0b10001, 0b01111],
        'e' => [0b00000, 0b00000, 0b01110, 0b10001, 0b11111, 0b10000, 0b01110],
        'f' => [0b00110, 0b01001, 0b01000, 0b11100, 0b01000, 0b01000, 0b01000],
        'g' => [0b00000, 0b01111, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110],
        'h' => [0b10000, 0b10000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001],
        'i' => [0b00100, 0b00000, 0b01100, 0b00100, 0b00100, 0b00100, 0b01110],
        'j' => [0b00010, 0b00000, 0b00110, 0b00010, 0b00010, 0b10010, 0b01100],
        'k' => [0b10000, 0b10000, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010],
        'l' => [0b01100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b01110],
        'm' => [0b00000, 0b00000, 0b11010, 0b10101, 0b10101, 0b10001, 0b10001],
        'n' => [0b00000, 0b00000, 0b10110, 0b11001, 0b10001, 0b10001, 0b10001],
        'o' => [0b00000, 0b00000, 0b01110, 0b10001, 0b10001, 0b10001, 0b01110],
        'p' => [0b00000, 0b11110, 0b10001, 0b10001, 0b11110, 0b10000, 0b10000],
        'q' => [0b00000, 0b01111, 0b10001, 0b10001, 0b01111, 0b00001, 0b00001],
        'r' => [0b00000, 0b00000, 0b10110, 0b11001, 0b10000, 0b10000, 0b10000],
        's' => [0b00000, 0b00000, 0b01110, 0b10000, 0b01110, 0b00001, 0b11110],
        't' => [0b01000, 0b01000, 0b11100, 0b01000, 0b01000, 0b01001, 0b00110],
        'u' => [0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b10011, 0b01101],
        'v' => [0b00000, 0b00000, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100],
        'w' => [0b00000, 0b00000, 0b10001, 0b10001, 0b10101, 0b10101, 0b01010],
        'x' => [0b00000, 0b00000, 0b10001, 0b01010, 0b00100, 0b01010, 0b10001],
        'y' => [0b00000, 0b10001, 0b10001, 0b10001, 0b01111, 0b00001, 0b01110],
        'z' => [0b00000, 0b00000, 0b11111, 0b00010, 0b00100, 0b01000, 0b11111],
        'B' => [0b11110, 0b10001, 0b10001, 0b11110, 0b10001, 0b10001, 0b11110],
        'E' => [0b11111, 0b10000, 0b10000, 0b11110, 0b10000, 0b10000, 0b11111],
        'G' => [0b01110, 0b10001, 0b10000, 0b10111, 0b10001, 0b10001, 0b01111],
        'H' => [0b10001, 0b10001, 0b10001, 0b11111, 0b10001, 0b10001, 0b10001],
        'K' => [0b10001, 0b10010, 0b10100, 0b11000, 0b10100, 0b10010, 0b10001],
        'M' => [0b10001, 0b11011, 0b10101, 0b10101, 0b10001, 0b10001, 0b10001],
        'N' => [0b10001, 0b10001, 0b11001, 0b10101, 0b10011, 0b10001, 0b10001],
        'T' => [0b11111, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100, 0b00100],
        'V' => [0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b01010, 0b00100],
        '(' => [0b00010, 0b00100, 0b01000, 0b01000, 0b01000, 0b00100, 0b00010],
        ')' => [0b01000, 0b00100, 0b00010, 0b00010, 0b00010, 0b00100, 0b01000],
        ',' => [0b00000, 0b00000, 0b00000, 0b00000, 0b01100, 0b00100, 0b01000],
        '.' => [0b00000, 0b00000, 0b00000, 0b00000, 0b00000, 0b01100, 0b01100],
        ':' => [0b00000, 0b01100, 0b01100, 0b00000, 0b01100, 0b01100, 0b00000],
        '/' => [0b00000, 0b00001, 0b00010, 0b00100, 0b01000, 0b10000, 0b00000],
        '-' => [0b00000, 0b00000, 0b00000, 0b11111, 0b00000, 0b00000, 0b00000],
        '+' => [0b00000, 0b00100, 0b00100, 0b11111, 0b00100, 0b00100, 0b00000],
        '=' => [0b00000, 0b00000, 0b11111, 0b00000, 0b11111, 0b00000, 0b00000],
        '<' => [0b00010, 0b00100, 0b01000, 0b10000, 0b01000, 0b00100, 0b00010],
        '>' => [0b01000, 0b00100, 0b00010, 0b00001, 0b00010, 0b00100, 0b01000],
        _ => [0b11111, 0b10001, 0b10001, 0b10001, 0b10001, 0b10001, 0b11111],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decade_labels() {
        assert_eq!(decade_label(0), "1");
        assert_eq!(decade_label(2), "100");
        assert_eq!(decade_label(3), "1k");
        assert_eq!(decade_label(5), "100k");
        assert_eq!(decade_label(6), "1M");
        assert_eq!(decade_label(-2), "1e-2");
    }

    #[test]
    fn renders_and_encodes() {
        let p = Plot {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series {
                label: "a".into(),
                color: [255, 0, 0],
                marker: Marker::Circle,
                points: vec![(10.0, 5.0, true), (1000.0, 500.0, false)],
            }],
            notes: vec!["note".into()],
            width: 400,
            height: 300,
        };
        let img = p.render();
        assert_eq!((img.width(), img.height()), (400, 300));
        assert!(img.pixels().any(|px| px.0 == [255, 0, 0]));
        let png = encode_png(&img).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}
