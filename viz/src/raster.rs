//! A CPU rasteriser of egui's tessellated output, and one-frame headless
//! rendering of any egui drawing code.
//!
//! egui turns shapes and text into triangle meshes (anti-aliased by
//! feathering: thin edge triangles whose vertex alpha falls to zero) over
//! one font-atlas texture. Filling those triangles with interpolated vertex
//! colour times a bilinearly sampled texture, blended with premultiplied
//! alpha in gamma space, is what egui's GPU back-ends do; done here on the
//! CPU it needs no display, no GPU and no system library, and gives the same
//! bytes on every machine (plain IEEE arithmetic, no fused operations).

use egui::epaint::{ClippedPrimitive, Primitive, TextureId, Vertex};
use egui::{Color32, Pos2, Rect, TexturesDelta};
use std::collections::HashMap;

/// An RGBA image, 8 bits per channel, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// `width * height * 4` bytes, premultiplied alpha (opaque after
    /// [`render`], which paints a background first).
    pub rgba: Vec<u8>,
}

impl Image {
    /// An image filled with `c`.
    pub fn filled(width: u32, height: u32, c: Color32) -> Image {
        let px = c.to_array();
        let mut rgba = Vec::with_capacity(width as usize * height as usize * 4);
        for _ in 0..width as usize * height as usize {
            rgba.extend_from_slice(&px);
        }
        Image {
            width,
            height,
            rgba,
        }
    }

    /// The pixel at `(x, y)`, if inside.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 4;
        self.rgba.get(i..i + 4).map(|p| [p[0], p[1], p[2], p[3]])
    }

    /// PNG bytes (8-bit RGBA).
    pub fn to_png(&self) -> Result<Vec<u8>, png::EncodingError> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgba);
            enc.set_depth(png::BitDepth::Eight);
            // Fast: a picture is written once and looked at; size matters little.
            enc.set_compression(png::Compression::Fast);
            let mut w = enc.write_header()?;
            w.write_image_data(&self.rgba)?;
        }
        Ok(out)
    }

    /// Decodes an 8-bit RGBA or RGB PNG (golden images in tests).
    pub fn from_png(bytes: &[u8]) -> Result<Image, png::DecodingError> {
        let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
        dec.set_transformations(png::Transformations::EXPAND);
        let mut r = dec.read_info()?;
        let mut buf = vec![0; r.output_buffer_size().unwrap_or(0)];
        let info = r.next_frame(&mut buf)?;
        buf.truncate(info.buffer_size());
        let rgba = match info.color_type {
            png::ColorType::Rgba => buf,
            png::ColorType::Rgb => buf
                .chunks_exact(3)
                .flat_map(|p| [p[0], p[1], p[2], 255])
                .collect(),
            png::ColorType::GrayscaleAlpha => buf
                .chunks_exact(2)
                .flat_map(|p| [p[0], p[0], p[0], p[1]])
                .collect(),
            _ => buf.iter().flat_map(|&g| [g, g, g, 255]).collect(),
        };
        Ok(Image {
            width: info.width,
            height: info.height,
            rgba,
        })
    }
}

/// A texture as the rasteriser samples it.
struct Tex {
    w: usize,
    h: usize,
    /// Premultiplied RGBA.
    px: Vec<[u8; 4]>,
}

/// The textures egui asked for, kept across frames.
#[derive(Default)]
pub struct Textures {
    map: HashMap<TextureId, Tex>,
}

impl Textures {
    /// Applies egui's texture updates (whole images and patches).
    pub fn apply(&mut self, delta: &TexturesDelta) {
        for (id, d) in &delta.set {
            let egui::ImageData::Color(img) = &d.image;
            let [w, h] = img.size;
            let px: Vec<[u8; 4]> = img.pixels.iter().map(|c| c.to_array()).collect();
            match d.pos {
                None => {
                    self.map.insert(*id, Tex { w, h, px });
                }
                Some([x0, y0]) => {
                    let Some(t) = self.map.get_mut(id) else {
                        continue;
                    };
                    for y in 0..h {
                        for x in 0..w {
                            let (tx, ty) = (x0 + x, y0 + y);
                            if tx < t.w && ty < t.h {
                                t.px[ty * t.w + tx] = px[y * w + x];
                            }
                        }
                    }
                }
            }
        }
        for id in &delta.free {
            self.map.remove(id);
        }
    }

    fn sample(&self, id: TextureId, u: f32, v: f32) -> [f32; 4] {
        let Some(t) = self.map.get(&id) else {
            return [255.0; 4];
        };
        if t.w == 0 || t.h == 0 {
            return [255.0; 4];
        }
        // Bilinear, clamped at the edges (egui's default texture options).
        let fx = (u * t.w as f32 - 0.5).clamp(0.0, (t.w - 1) as f32);
        let fy = (v * t.h as f32 - 0.5).clamp(0.0, (t.h - 1) as f32);
        let (x0, y0) = (fx as usize, fy as usize);
        let (x1, y1) = ((x0 + 1).min(t.w - 1), (y0 + 1).min(t.h - 1));
        let (ax, ay) = (fx - x0 as f32, fy - y0 as f32);
        let p = |x: usize, y: usize| t.px[y * t.w + x];
        let (a, b, c, d) = (p(x0, y0), p(x1, y0), p(x0, y1), p(x1, y1));
        let mut out = [0.0; 4];
        for k in 0..4 {
            let top = a[k] as f32 * (1.0 - ax) + b[k] as f32 * ax;
            let bot = c[k] as f32 * (1.0 - ax) + d[k] as f32 * ax;
            out[k] = top * (1.0 - ay) + bot * ay;
        }
        out
    }
}

/// Draws `prims` over `img` (positions in points, `ppp` pixels per point).
pub fn rasterise(img: &mut Image, prims: &[ClippedPrimitive], tex: &Textures, ppp: f32) {
    let full = Rect::from_min_max(Pos2::ZERO, Pos2::new(img.width as f32, img.height as f32));
    for p in prims {
        let Primitive::Mesh(mesh) = &p.primitive else {
            continue;
        };
        let clip = Rect::from_min_max(
            (p.clip_rect.min.to_vec2() * ppp).to_pos2(),
            (p.clip_rect.max.to_vec2() * ppp).to_pos2(),
        )
        .intersect(full);
        if clip.width() <= 0.0 || clip.height() <= 0.0 {
            continue;
        }
        for tri in mesh.indices.chunks_exact(3) {
            let v = |i: u32| mesh.vertices.get(i as usize);
            if let (Some(a), Some(b), Some(c)) = (v(tri[0]), v(tri[1]), v(tri[2])) {
                triangle(img, clip, ppp, [a, b, c], mesh.texture_id, tex);
            }
        }
    }
}

fn triangle(
    img: &mut Image,
    clip: Rect,
    ppp: f32,
    v: [&Vertex; 3],
    tex_id: TextureId,
    tex: &Textures,
) {
    let p = v.map(|v| (v.pos.x * ppp, v.pos.y * ppp));
    let area = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[1].1 - p[0].1) * (p[2].0 - p[0].0);
    if area.abs() < 1e-6 || !area.is_finite() {
        return;
    }
    let minx = p
        .iter()
        .map(|q| q.0)
        .fold(f32::INFINITY, f32::min)
        .max(clip.min.x);
    let maxx = p
        .iter()
        .map(|q| q.0)
        .fold(f32::NEG_INFINITY, f32::max)
        .min(clip.max.x);
    let miny = p
        .iter()
        .map(|q| q.1)
        .fold(f32::INFINITY, f32::min)
        .max(clip.min.y);
    let maxy = p
        .iter()
        .map(|q| q.1)
        .fold(f32::NEG_INFINITY, f32::max)
        .min(clip.max.y);
    if minx >= maxx || miny >= maxy {
        return;
    }
    let (x0, x1) = (minx.floor() as i64, maxx.ceil() as i64);
    let (y0, y1) = (miny.floor() as i64, maxy.ceil() as i64);
    let col = v.map(|v| v.color.to_array().map(|c| c as f32));
    // The font atlas's white pixel: most meshes sample only it.
    let flat_uv = v[0].uv == v[1].uv && v[1].uv == v[2].uv;
    let flat_tex = flat_uv.then(|| tex.sample(tex_id, v[0].uv.x, v[0].uv.y));
    // Edge functions on a 1/256-pixel grid, in integers: exact, so a pixel
    // centre on an edge two triangles share is decided the same way by both
    // (the top-left rule below takes it for exactly one). Floating-point
    // barycentrics left holes along shared edges.
    const SUB: f32 = 256.0;
    // Beyond this the products could overflow; nothing drawn is that far.
    if p.iter().any(|q| q.0.abs() > 4.0e6 || q.1.abs() > 4.0e6) {
        return;
    }
    let q = p.map(|(x, y)| ((x * SUB).round() as i64, (y * SUB).round() as i64));
    let edge = |a: (i64, i64), b: (i64, i64), c: (i64, i64)| {
        (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)
    };
    let area2 = edge(q[0], q[1], q[2]);
    if area2 == 0 {
        return;
    }
    let sign = area2.signum();
    // Edge i is the one opposite vertex i, directed as the positively
    // oriented triangle runs; a centre exactly on it belongs to this
    // triangle when the edge points into one fixed half of directions.
    let owns = |a: (i64, i64), b: (i64, i64)| {
        let (dx, dy) = ((b.0 - a.0) * sign, (b.1 - a.1) * sign);
        dy > 0 || (dy == 0 && dx > 0)
    };
    let own = [owns(q[1], q[2]), owns(q[2], q[0]), owns(q[0], q[1])];
    let inv = 1.0 / (area2 * sign) as f32;
    let w = img.width as usize;
    for y in y0.max(0)..y1.min(img.height as i64) {
        let py = y as f32 + 0.5;
        if py < clip.min.y || py >= clip.max.y {
            continue;
        }
        for x in x0.max(0)..x1.min(img.width as i64) {
            let px = x as f32 + 0.5;
            if px < clip.min.x || px >= clip.max.x {
                continue;
            }
            let c = (
                x * SUB as i64 + SUB as i64 / 2,
                y * SUB as i64 + SUB as i64 / 2,
            );
            let e = [
                edge(q[1], q[2], c) * sign,
                edge(q[2], q[0], c) * sign,
                edge(q[0], q[1], c) * sign,
            ];
            if (0..3).any(|i| e[i] < 0 || (e[i] == 0 && !own[i])) {
                continue;
            }
            // Barycentric weights.
            let (w0, w1) = (e[0] as f32 * inv, e[1] as f32 * inv);
            let w2 = 1.0 - w0 - w1;
            let t = match flat_tex {
                Some(t) => t,
                None => {
                    let u = w0 * v[0].uv.x + w1 * v[1].uv.x + w2 * v[2].uv.x;
                    let vv = w0 * v[0].uv.y + w1 * v[1].uv.y + w2 * v[2].uv.y;
                    tex.sample(tex_id, u, vv)
                }
            };
            let mut src = [0.0f32; 4];
            for k in 0..4 {
                let c = w0 * col[0][k] + w1 * col[1][k] + w2 * col[2][k];
                src[k] = c * t[k] / 255.0;
            }
            let a = src[3] / 255.0;
            if a <= 0.0 {
                continue;
            }
            let i = (y as usize * w + x as usize) * 4;
            let Some(dst) = img.rgba.get_mut(i..i + 4) else {
                continue;
            };
            for k in 0..4 {
                let d = dst[k] as f32;
                dst[k] = (src[k] + d * (1.0 - a)).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}

/// Runs `draw` as one egui frame of `width` × `height` points at
/// `pixels_per_point`, and returns the picture. The frame runs twice (egui
/// sizes some things from the previous frame); the second is drawn.
pub fn render(
    width: u32,
    height: u32,
    pixels_per_point: f32,
    background: Color32,
    mut draw: impl FnMut(&egui::Context),
) -> Image {
    let ctx = egui::Context::default();
    ctx.set_visuals(egui::Visuals::light());
    let ppp = if pixels_per_point.is_finite() && pixels_per_point > 0.0 {
        pixels_per_point
    } else {
        1.0
    };
    ctx.set_pixels_per_point(ppp);
    let input = || egui::RawInput {
        screen_rect: Some(Rect::from_min_size(
            Pos2::ZERO,
            egui::vec2(width as f32 / ppp, height as f32 / ppp),
        )),
        ..Default::default()
    };
    let mut textures = Textures::default();
    let first = ctx.run(input(), &mut draw);
    textures.apply(&first.textures_delta);
    let out = ctx.run(input(), &mut draw);
    textures.apply(&out.textures_delta);
    let prims = ctx.tessellate(out.shapes, out.pixels_per_point);
    let mut img = Image::filled(width, height, background);
    rasterise(&mut img, &prims, &textures, out.pixels_per_point);
    img
}

/// How two images differ: the share of pixels whose largest channel
/// difference exceeds `threshold` (golden-image comparison).
pub fn diff_fraction(a: &Image, b: &Image, threshold: u8) -> Option<f64> {
    if a.width != b.width || a.height != b.height {
        return None;
    }
    let n = a.width as usize * a.height as usize;
    let bad = a
        .rgba
        .chunks_exact(4)
        .zip(b.rgba.chunks_exact(4))
        .filter(|(p, q)| {
            p.iter()
                .zip(q.iter())
                .any(|(x, y)| x.abs_diff(*y) > threshold)
        })
        .count();
    Some(bad as f64 / n.max(1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_filled_rectangle_and_text_come_out_where_drawn() {
        let img = render(120, 60, 1.0, Color32::WHITE, |ctx| {
            let p = ctx.layer_painter(egui::LayerId::background());
            p.rect_filled(
                Rect::from_min_max(Pos2::new(10.0, 10.0), Pos2::new(50.0, 30.0)),
                0.0,
                Color32::from_rgb(200, 0, 0),
            );
            p.text(
                Pos2::new(60.0, 40.0),
                egui::Align2::LEFT_TOP,
                "Hg",
                egui::FontId::proportional(14.0),
                Color32::BLACK,
            );
        });
        assert_eq!(img.pixel(30, 20), Some([200, 0, 0, 255]));
        assert_eq!(img.pixel(5, 5), Some([255, 255, 255, 255]));
        // Some dark glyph pixels in the text's box, none outside.
        let dark = |x0: u32, x1: u32, y0: u32, y1: u32| {
            (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .filter(|&(x, y)| img.pixel(x, y).is_some_and(|p| p[0] < 100))
                .count()
        };
        assert!(dark(60, 90, 40, 58) > 10);
        assert_eq!(dark(0, 55, 35, 60), 0);
        let back = Image::from_png(&img.to_png().unwrap()).unwrap();
        assert_eq!(back, img);
    }

    #[test]
    fn triangles_sharing_edges_cover_each_pixel_exactly_once() {
        // A square cut into a fan of eight triangles around its centre, all
        // corners on pixel centres (the worst case for edge decisions), in
        // a half-transparent colour: a hole shows white, a pixel drawn twice
        // shows darker.
        let mut mesh = egui::Mesh::default();
        let c = Color32::from_rgba_premultiplied(0, 0, 100, 128);
        let ring = [
            (10.5, 10.5),
            (30.5, 10.5),
            (50.5, 10.5),
            (50.5, 30.5),
            (50.5, 50.5),
            (30.5, 50.5),
            (10.5, 50.5),
            (10.5, 30.5),
        ];
        mesh.colored_vertex(Pos2::new(30.5, 30.5), c);
        for (x, y) in ring {
            mesh.colored_vertex(Pos2::new(x, y), c);
        }
        for i in 0..8u32 {
            mesh.add_triangle(0, 1 + i, 1 + (i + 1) % 8);
        }
        let prims = vec![ClippedPrimitive {
            clip_rect: Rect::from_min_max(Pos2::ZERO, Pos2::new(64.0, 64.0)),
            primitive: Primitive::Mesh(mesh),
        }];
        let mut img = Image::filled(64, 64, Color32::WHITE);
        rasterise(&mut img, &prims, &Textures::default(), 1.0);
        let inside = img.pixel(20, 40).unwrap();
        assert_ne!(inside, [255, 255, 255, 255]);
        for y in 11..50 {
            for x in 11..50 {
                assert_eq!(img.pixel(x, y), Some(inside), "pixel ({x}, {y})");
            }
        }
        assert_eq!(img.pixel(5, 5), Some([255, 255, 255, 255]));
    }
}
