//! Image textures: a linear RGBA float image looked up by `uv` with bilinear filtering.
//!
//! Orientation: `uv = (0, 0)` is the bottom-left corner of the image and `v` grows upwards
//! (the OpenGL / pbrt / Mitsuba / OBJ convention; glTF's `v` grows downwards and its loader
//! flips `v` itself). Texels are stored as in the file, row 0 at the top, so row `r` covers
//! `v` in `[1 - (r + 1) / height, 1 - r / height]` and texel `(c, r)` has its centre at
//! `uv = ((c + 0.5) / width, 1 - (r + 0.5) / height)`.

use glam::{Vec2, Vec4};

/// What a lookup outside `[0, 1]` (and bilinear filtering at the border) sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub enum Wrap {
    /// Tile the image.
    #[default]
    Repeat,
    /// Extend the border texels.
    Clamp,
    /// Tile with every other copy mirrored, so the edges meet seamlessly.
    Mirror,
}

impl Wrap {
    /// Maps a texel index (possibly out of range) to one in `0..n`.
    #[inline]
    fn index(self, i: i64, n: usize) -> usize {
        let n = n as i64;
        let j = match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::Clamp => i.clamp(0, n - 1),
            Wrap::Mirror => {
                let m = i.rem_euclid(2 * n);
                if m >= n {
                    2 * n - 1 - m
                } else {
                    m
                }
            }
        };
        j as usize
    }
}

/// A texture image in linear RGBA float (decoding from sRGB happens at load, in glint-io).
/// `uv = (0, 0)` is the BOTTOM-left of the image; see the module documentation.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageTexture {
    pub width: u32,
    pub height: u32,
    /// Row-major, row 0 = TOP of the image as stored in the file.
    pub texels: Vec<[f32; 4]>,
    /// Wrap along `u` (columns), and along `v` too unless [`ImageTexture::wrap_v`] differs.
    pub wrap: Wrap,
    /// Wrap along `v` (rows): glTF samplers set `wrapS` and `wrapT` separately.
    pub wrap_v: Wrap,
}

impl ImageTexture {
    /// Checks that the image is non-empty and `texels` holds exactly `width * height` texels.
    /// Non-finite channel values are replaced by 0.
    pub fn new(width: u32, height: u32, mut texels: Vec<[f32; 4]>, wrap: Wrap) -> Result<ImageTexture, String> {
        if width == 0 || height == 0 {
            return Err(format!("texture dimensions must be non-zero, got {width}x{height}"));
        }
        let n = (width as usize)
            .checked_mul(height as usize)
            .ok_or_else(|| format!("texture {width}x{height} is too large"))?;
        if texels.len() != n {
            return Err(format!(
                "texture {width}x{height} needs {n} texels, got {}",
                texels.len()
            ));
        }
        for t in texels.iter_mut() {
            for c in t.iter_mut() {
                if !c.is_finite() {
                    *c = 0.0;
                }
            }
        }
        Ok(ImageTexture {
            width,
            height,
            texels,
            wrap,
            wrap_v: wrap,
        })
    }

    /// The same image with `wrap_v` along `v` (rows) instead.
    pub fn with_wrap_v(self, wrap_v: Wrap) -> ImageTexture {
        ImageTexture { wrap_v, ..self }
    }

    /// The texel at column `x`, row `y` (row 0 = top), indices wrapped by `self.wrap` and
    /// `self.wrap_v`.
    #[inline]
    fn texel(&self, x: i64, y: i64) -> Vec4 {
        let (w, h) = (self.width as usize, self.height as usize);
        let (c, r) = (self.wrap.index(x, w), self.wrap_v.index(y, h));
        Vec4::from_array(self.texels[r * w + c])
    }

    /// Bilinear lookup at `uv` (texel centres as in the module documentation). Non-finite
    /// coordinates are treated as 0.
    pub fn eval(&self, uv: Vec2) -> Vec4 {
        let finite = |x: f32| if x.is_finite() { x } else { 0.0 };
        // Continuous texel coordinates: texel (c, r)'s centre at (c, r) exactly. In f64 so
        // large tiling coordinates keep their sub-texel position.
        let x = f64::from(finite(uv.x)) * f64::from(self.width) - 0.5;
        let y = (1.0 - f64::from(finite(uv.y))) * f64::from(self.height) - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        // Saturating casts keep absurd coordinates in range of i64 arithmetic.
        let limit = 1u64 << 52;
        let (x0, y0) = (
            x0.clamp(-(limit as f64), limit as f64) as i64,
            y0.clamp(-(limit as f64), limit as f64) as i64,
        );
        let top = self.texel(x0, y0) * (1.0 - fx) + self.texel(x0 + 1, y0) * fx;
        let bottom = self.texel(x0, y0 + 1) * (1.0 - fx) + self.texel(x0 + 1, y0 + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// Mean of all texels (what a filter covering the whole image returns).
    pub fn mean(&self) -> Vec4 {
        let mut acc = [0.0f64; 4];
        for t in &self.texels {
            for k in 0..4 {
                acc[k] += f64::from(t[k]);
            }
        }
        let n = self.texels.len().max(1) as f64;
        Vec4::new(
            (acc[0] / n) as f32,
            (acc[1] / n) as f32,
            (acc[2] / n) as f32,
            (acc[3] / n) as f32,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 4x3 texture whose texel (c, r) is (c, r, 10 c + r, 1).
    fn grid(wrap: Wrap) -> ImageTexture {
        let (w, h) = (4u32, 3u32);
        let texels = (0..w * h)
            .map(|i| {
                let (c, r) = ((i % w) as f32, (i / w) as f32);
                [c, r, 10.0 * c + r, 1.0]
            })
            .collect();
        ImageTexture::new(w, h, texels, wrap).unwrap()
    }

    fn centre(t: &ImageTexture, c: u32, r: u32) -> Vec2 {
        Vec2::new(
            (c as f32 + 0.5) / t.width as f32,
            1.0 - (r as f32 + 0.5) / t.height as f32,
        )
    }

    fn close(a: Vec4, b: Vec4) -> bool {
        (a - b).abs().max_element() < 1e-5
    }

    #[test]
    fn texel_centres_return_the_texel() {
        for wrap in [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror] {
            let t = grid(wrap);
            for r in 0..3 {
                for c in 0..4 {
                    let v = t.eval(centre(&t, c, r));
                    let want = Vec4::new(c as f32, r as f32, 10.0 * c as f32 + r as f32, 1.0);
                    assert!(close(v, want), "{wrap:?} ({c}, {r}): {v} vs {want}");
                }
            }
        }
    }

    #[test]
    fn bilinear_between_centres() {
        let t = grid(Wrap::Clamp);
        // Half-way between (1, 1) and (2, 1), and a quarter of the way down to row 2.
        let uv = Vec2::new(2.0 / 4.0, 1.0 - 1.75 / 3.0);
        assert!(close(t.eval(uv), Vec4::new(1.5, 1.25, 16.25, 1.0)), "{}", t.eval(uv));
    }

    #[test]
    fn v_orientation_bottom_left_origin() {
        let t = grid(Wrap::Clamp);
        // v near 1 is the top row (row 0), v near 0 the bottom row (row 2).
        assert!(close(t.eval(Vec2::new(0.0, 0.999)), Vec4::new(0.0, 0.0, 0.0, 1.0)));
        assert!(close(t.eval(Vec2::new(0.0, 0.001)), Vec4::new(0.0, 2.0, 2.0, 1.0)));
        assert!(close(t.eval(Vec2::new(0.999, 0.999)), Vec4::new(3.0, 0.0, 30.0, 1.0)));
        // With repeat, the very top edge blends the top row with the bottom one (they meet
        // when tiling); just inside the top row's centre it is the top row again.
        let r = grid(Wrap::Repeat);
        let top_edge = r.eval(Vec2::new(0.125, 0.999));
        assert!(top_edge.y < 1.0 && top_edge.y > 0.0, "{top_edge}");
        assert!(close(r.eval(centre(&r, 0, 0)), Vec4::new(0.0, 0.0, 0.0, 1.0)));
    }

    #[test]
    fn wrap_modes() {
        let (rep, cla, mir) = (grid(Wrap::Repeat), grid(Wrap::Clamp), grid(Wrap::Mirror));
        // One texture width to the right of texel (1, 1)'s centre.
        let uv = centre(&rep, 1, 1) + Vec2::new(1.0, 0.0);
        assert!(close(rep.eval(uv), rep.eval(centre(&rep, 1, 1))));
        assert!(close(cla.eval(uv), cla.eval(centre(&cla, 3, 1))));
        // Mirror: column 5 (one past the right edge by 1.5 texels) reflects to column 2.
        assert!(close(mir.eval(uv), mir.eval(centre(&mir, 2, 1))));
        // Negative coordinates.
        let uv = centre(&rep, 0, 1) - Vec2::new(0.25, 0.0); // one texel left of column 0: column -1
        assert!(close(rep.eval(uv), rep.eval(centre(&rep, 3, 1))));
        assert!(close(cla.eval(uv), cla.eval(centre(&cla, 0, 1))));
        assert!(close(mir.eval(uv), mir.eval(centre(&mir, 0, 1))));
        // Half-way across the right border: repeat blends column 3 with 0, clamp and mirror
        // see column 3 on both sides.
        let edge = Vec2::new(1.0, centre(&rep, 0, 1).y);
        assert!(
            close(rep.eval(edge), Vec4::new(1.5, 1.0, 16.0, 1.0)),
            "{}",
            rep.eval(edge)
        );
        assert!(close(cla.eval(edge), Vec4::new(3.0, 1.0, 31.0, 1.0)));
        assert!(close(mir.eval(edge), Vec4::new(3.0, 1.0, 31.0, 1.0)));
        // Far away and non-finite coordinates stay finite.
        for uv in [Vec2::new(1e9, -3e9), Vec2::new(f32::NAN, f32::INFINITY)] {
            for t in [&rep, &cla, &mir] {
                assert!(t.eval(uv).is_finite());
            }
        }
    }

    #[test]
    fn wrap_per_axis() {
        // Clamp along u, repeat along v, and the other way round.
        let uv = centre(&grid(Wrap::Clamp), 1, 1) + Vec2::new(1.0, 1.0);
        let clamp_u = grid(Wrap::Clamp).with_wrap_v(Wrap::Repeat);
        assert_eq!((clamp_u.wrap, clamp_u.wrap_v), (Wrap::Clamp, Wrap::Repeat));
        assert!(close(clamp_u.eval(uv), clamp_u.eval(centre(&clamp_u, 3, 1))));
        let clamp_v = grid(Wrap::Repeat).with_wrap_v(Wrap::Clamp);
        assert!(close(clamp_v.eval(uv), clamp_v.eval(centre(&clamp_v, 1, 0))));
        // Mirror along v: one row past the top edge reflects to row 0, then row 1.
        let mirror_v = grid(Wrap::Repeat).with_wrap_v(Wrap::Mirror);
        let up = |r: f32| Vec2::new(centre(&mirror_v, 2, 0).x, 1.0 + (r + 0.5) / 3.0);
        assert!(close(mirror_v.eval(up(0.0)), mirror_v.eval(centre(&mirror_v, 2, 0))));
        assert!(close(mirror_v.eval(up(1.0)), mirror_v.eval(centre(&mirror_v, 2, 1))));
        assert_eq!(grid(Wrap::Mirror).wrap_v, Wrap::Mirror, "new() wraps both axes alike");
    }

    #[test]
    fn mean_and_validation() {
        let t = grid(Wrap::Repeat);
        assert!(close(t.mean(), Vec4::new(1.5, 1.0, 16.0, 1.0)));
        assert!(ImageTexture::new(0, 1, vec![], Wrap::Repeat).is_err());
        assert!(ImageTexture::new(2, 2, vec![[0.0; 4]; 3], Wrap::Repeat).is_err());
        let t = ImageTexture::new(1, 1, vec![[f32::NAN, 1.0, f32::INFINITY, 0.5]], Wrap::Clamp).unwrap();
        assert_eq!(t.texels[0], [0.0, 1.0, 0.0, 0.5]);
        assert_eq!(t.eval(Vec2::new(0.3, 0.8)), Vec4::new(0.0, 1.0, 0.0, 0.5));
    }
}
