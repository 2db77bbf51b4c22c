//! Minimal drawing on [`RgbImage`]s: a built-in 5×7 bitmap font for labels and numbers, and the
//! 2×3 panorama tiling of the six views (as WMNav shows them to the VLM).

use crate::error::GeometryError;
use crate::image::RgbImage;
use crate::view::ViewLabel;

/// Glyph rows (5 bits each, most significant bit on the left), top to bottom.
type Glyph = [u8; 7];

fn glyph(c: char) -> Option<Glyph> {
    Some(match c {
        '0' => [0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e],
        '1' => [0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e],
        '2' => [0x0e, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1f],
        '3' => [0x1e, 0x01, 0x01, 0x0e, 0x01, 0x01, 0x1e],
        '4' => [0x02, 0x06, 0x0a, 0x12, 0x1f, 0x02, 0x02],
        '5' => [0x1f, 0x10, 0x1e, 0x01, 0x01, 0x11, 0x0e],
        '6' => [0x06, 0x08, 0x10, 0x1e, 0x11, 0x11, 0x0e],
        '7' => [0x1f, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0e, 0x11, 0x11, 0x0e, 0x11, 0x11, 0x0e],
        '9' => [0x0e, 0x11, 0x11, 0x0f, 0x01, 0x02, 0x0c],
        'A' => [0x0e, 0x11, 0x11, 0x1f, 0x11, 0x11, 0x11],
        'n' => [0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11],
        'g' => [0x00, 0x0f, 0x11, 0x11, 0x0f, 0x01, 0x0e],
        'l' => [0x0c, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0e],
        'e' => [0x00, 0x00, 0x0e, 0x11, 0x1f, 0x10, 0x0e],
        ' ' => [0; 7],
        _ => return None,
    })
}

/// Whether [`draw_text`] has a glyph for `c` (digits, space and the letters of "Angle").
pub fn has_glyph(c: char) -> bool {
    glyph(c).is_some()
}

/// Size in pixels of `text` drawn at `scale` (each glyph cell is 6×8 font pixels including
/// spacing), as `(width, height)`.
pub fn text_size(text: &str, scale: u32) -> (u32, u32) {
    let n = text.chars().count() as u32;
    (n * 6 * scale, 8 * scale)
}

/// Draws `text` with its top-left corner at `(x, y)`, each font pixel a `scale × scale` block of
/// `color`, on an optional background box one font pixel wider on each side. Characters without a
/// glyph (see [`has_glyph`]) draw as a filled box, so a missing glyph is visible rather than
/// silently dropped. Pixels outside the image are skipped.
pub fn draw_text(
    image: &mut RgbImage,
    x: i64,
    y: i64,
    text: &str,
    scale: u32,
    color: [u8; 3],
    background: Option<[u8; 3]>,
) {
    let scale = i64::from(scale.max(1));
    let mut put = |px: i64, py: i64, c: [u8; 3]| {
        if let (Ok(px), Ok(py)) = (u32::try_from(px), u32::try_from(py))
            && let Some(p) = image.get_mut(px, py)
        {
            *p = c;
        }
    };
    if let Some(bg) = background {
        let (w, h) = text_size(text, scale as u32);
        for py in (y - scale)..(y + i64::from(h)) {
            for px in (x - scale)..(x + i64::from(w)) {
                put(px, py, bg);
            }
        }
    }
    for (i, c) in text.chars().enumerate() {
        let rows = glyph(c).unwrap_or([0x1f; 7]);
        let gx = x + i as i64 * 6 * scale;
        for (r, bits) in rows.iter().enumerate() {
            for col in 0..5 {
                if bits & (0x10 >> col) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            put(gx + col * scale + dx, y + r as i64 * scale + dy, color);
                        }
                    }
                }
            }
        }
    }
}

/// Blends `color` over the pixel at `(x, y)` with opacity `alpha` in `[0, 1]`; outside the image
/// nothing happens.
pub fn blend_pixel(image: &mut RgbImage, x: i64, y: i64, color: [u8; 3], alpha: f64) {
    let a = alpha.clamp(0.0, 1.0);
    if let (Ok(px), Ok(py)) = (u32::try_from(x), u32::try_from(y))
        && let Some(p) = image.get_mut(px, py)
    {
        for (dst, src) in p.iter_mut().zip(color) {
            *dst = (f64::from(*dst) * (1.0 - a) + f64::from(src) * a).round() as u8;
        }
    }
}

/// Fills the disk of radius `radius` (pixels) centred on the continuous position `(cx, cy)`,
/// covering the pixels whose centres lie inside it.
pub fn fill_circle(
    image: &mut RgbImage,
    cx: f64,
    cy: f64,
    radius: f64,
    color: [u8; 3],
    alpha: f64,
) {
    if !(cx.is_finite() && cy.is_finite() && radius.is_finite()) || radius <= 0.0 {
        return;
    }
    let (x0, x1) = ((cx - radius).floor() as i64, (cx + radius).ceil() as i64);
    let (y0, y1) = ((cy - radius).floor() as i64, (cy + radius).ceil() as i64);
    for y in y0.max(-1)..=y1.min(i64::from(image.height())) {
        for x in x0.max(-1)..=x1.min(i64::from(image.width())) {
            let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
            if dx * dx + dy * dy <= radius * radius {
                blend_pixel(image, x, y, color, alpha);
            }
        }
    }
}

/// Draws a segment of the given `width` (pixels) between continuous positions `a` and `b`,
/// with round ends: every pixel whose centre is within `width / 2` of the segment.
pub fn draw_line(
    image: &mut RgbImage,
    a: (f64, f64),
    b: (f64, f64),
    width: f64,
    color: [u8; 3],
    alpha: f64,
) {
    let finite = [a.0, a.1, b.0, b.1, width].iter().all(|v| v.is_finite());
    if !finite || width <= 0.0 {
        return;
    }
    let r = width / 2.0;
    // Clip the bounding box to the image (plus the pen) so huge segments cost only what is shown.
    let (w, h) = (f64::from(image.width()), f64::from(image.height()));
    let x0 = (a.0.min(b.0) - r).floor().max(-1.0) as i64;
    let x1 = (a.0.max(b.0) + r).ceil().min(w) as i64;
    let y0 = (a.1.min(b.1) - r).floor().max(-1.0) as i64;
    let y1 = (a.1.max(b.1) + r).ceil().min(h) as i64;
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            let t = if len2 > 0.0 {
                (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (qx, qy) = (a.0 + t * dx - px, a.1 + t * dy - py);
            if qx * qx + qy * qy <= r * r {
                blend_pixel(image, x, y, color, alpha);
            }
        }
    }
}

/// Gap between panorama tiles, in pixels (WMNav-style tiling as the agent issue specifies).
pub const PANORAMA_GAP_PX: u32 = 10;

/// The size of [`tile_panorama`]'s image for views of `width × height`: `3W + 2·gap` by
/// `2H + gap`.
///
/// # Errors
/// [`GeometryError::ImageSize`] when that exceeds the image size limit; [`tile_panorama`]
/// succeeds whenever this does.
pub fn panorama_size(width: u32, height: u32, gap_px: u32) -> Result<(u32, u32), GeometryError> {
    let too_big = || GeometryError::ImageSize { width: u32::MAX, height: u32::MAX };
    let total_w = width
        .checked_mul(3)
        .and_then(|v| v.checked_add(gap_px.checked_mul(2)?))
        .ok_or_else(too_big)?;
    let total_h = height.checked_mul(2).and_then(|v| v.checked_add(gap_px)).ok_or_else(too_big)?;
    crate::image::check_size(total_w, total_h)?;
    Ok((total_w, total_h))
}

/// Tiles the six views (in [`ViewLabel::ALL`] order) into one image of `3W + 2·gap` by
/// `2H + gap` pixels: 30, 90, 150 on the top row and 210, 270, 330 on the bottom row, separated
/// by `gap_px` of white, each labelled "Angle α" in its top-left corner when `labels` is set.
/// Views of different sizes are placed at the size of the first one (cropped or padded with
/// black).
///
/// # Errors
/// [`GeometryError::ImageSize`] when the tiled image would exceed the image size limit.
pub fn tile_panorama(
    views: [&RgbImage; 6],
    gap_px: u32,
    labels: bool,
) -> Result<RgbImage, GeometryError> {
    let (w, h) = (views[0].width(), views[0].height());
    let (total_w, total_h) = panorama_size(w, h, gap_px)?;
    let mut out = RgbImage::filled(total_w, total_h, [255, 255, 255])?;
    for (view, image) in ViewLabel::ALL.iter().zip(views) {
        let (row, col) = view.panorama_tile();
        let (ox, oy) = (col as u32 * (w + gap_px), row as u32 * (h + gap_px));
        // Row by row: the part of each source row that fits, black where the source is short.
        let copy_w = image.width().min(w) as usize;
        let out_w = total_w as usize;
        let dst = out.as_mut_slice();
        for y in 0..h {
            let start = (oy + y) as usize * out_w + ox as usize;
            let line = &mut dst[start..start + w as usize];
            if y < image.height() {
                line[..copy_w].copy_from_slice(&image.row(y)[..copy_w]);
                line[copy_w..].fill([0, 0, 0]);
            } else {
                line.fill([0, 0, 0]);
            }
        }
        if labels {
            let scale = (h / 160).max(2);
            let margin = i64::from(2 * scale);
            draw_text(
                &mut out,
                i64::from(ox) + margin,
                i64::from(oy) + margin,
                &format!("Angle {}", view.degrees()),
                scale,
                [255, 255, 255],
                Some([0, 0, 0]),
            );
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digits_and_label_letters_have_glyphs() {
        assert!("Angle 0123456789".chars().all(has_glyph));
        assert!(!has_glyph('?'));
        assert_eq!(text_size("Angle 30", 2), (96, 16));
    }

    #[test]
    fn text_is_drawn_where_asked() {
        let mut img = RgbImage::filled(20, 10, [0, 0, 0]).unwrap();
        draw_text(&mut img, 1, 1, "1", 1, [255, 0, 0], None);
        // Glyph '1' row 0 is 0b00100: one pixel at column 1 + 2.
        assert_eq!(*img.get(3, 1).unwrap(), [255, 0, 0]);
        assert_eq!(*img.get(2, 1).unwrap(), [0, 0, 0]);
        // Row 6 is 0b01110: glyph columns 1..=3.
        assert!((1..=3).all(|c| *img.get(1 + c, 7).unwrap() == [255, 0, 0]));
        // Off-image text does not panic.
        draw_text(&mut img, -50, -50, "123", 3, [1, 1, 1], Some([2, 2, 2]));
        draw_text(&mut img, 18, 8, "88", 4, [1, 1, 1], Some([2, 2, 2]));
    }

    #[test]
    fn lines_circles_and_blending() {
        let mut img = RgbImage::filled(10, 10, [0, 0, 0]).unwrap();
        draw_line(&mut img, (0.0, 5.0), (10.0, 5.0), 1.0, [255, 255, 255], 1.0);
        // Row 4 (centres at y = 4.5) is within 0.5 of y = 5: covered; row 6 is not.
        assert!((0..10).all(|x| *img.get(x, 4).unwrap() == [255, 255, 255]));
        assert_eq!(*img.get(3, 6).unwrap(), [0, 0, 0]);
        fill_circle(&mut img, 2.0, 2.0, 1.0, [0, 100, 0], 0.5);
        assert_eq!(*img.get(1, 1).unwrap(), [0, 50, 0]);
        assert_eq!(*img.get(3, 3).unwrap(), [0, 0, 0]);
        // Degenerate and off-image inputs do nothing and do not panic.
        draw_line(&mut img, (f64::NAN, 0.0), (1.0, 1.0), 2.0, [1, 2, 3], 1.0);
        draw_line(&mut img, (-1e12, -1e12), (1e12, 1e12), 3.0, [9, 9, 9], 1.0);
        fill_circle(&mut img, -100.0, -100.0, 5.0, [1, 1, 1], 1.0);
        assert_eq!(*img.get(0, 0).unwrap(), [9, 9, 9]);
    }

    #[test]
    fn panorama_places_views_in_two_rows_of_three() {
        let views: [RgbImage; 6] =
            std::array::from_fn(|i| RgbImage::filled(4, 3, [i as u8 * 10, 0, 0]).unwrap());
        let p = tile_panorama(views.each_ref(), 0, false).unwrap();
        assert_eq!((p.width(), p.height()), (12, 6));
        assert_eq!(p.get(0, 0).unwrap()[0], 0); // 30
        assert_eq!(p.get(4, 0).unwrap()[0], 10); // 90
        assert_eq!(p.get(8, 2).unwrap()[0], 20); // 150
        assert_eq!(p.get(0, 3).unwrap()[0], 30); // 210
        assert_eq!(p.get(11, 5).unwrap()[0], 50); // 330
        // With a 2 px gap: 3·4 + 2·2 = 16 wide, 2·3 + 2 = 8 high, white between tiles.
        let p = tile_panorama(views.each_ref(), 2, false).unwrap();
        assert_eq!((p.width(), p.height()), (16, 8));
        assert_eq!(*p.get(4, 0).unwrap(), [255, 255, 255]);
        assert_eq!(p.get(6, 0).unwrap()[0], 10); // 90 starts after the gap
        assert_eq!(p.get(15, 7).unwrap()[0], 50); // 330
        // Labels: white glyph pixels on a black box at the top-left of each tile.
        let big: [RgbImage; 6] =
            std::array::from_fn(|_| RgbImage::filled(320, 240, [90, 90, 90]).unwrap());
        let p = tile_panorama(big.each_ref(), PANORAMA_GAP_PX, true).unwrap();
        let label_box = (0..60).flat_map(|x| (0..20).map(move |y| (x, y)));
        let white =
            label_box.clone().filter(|&(x, y)| *p.get(x, y).unwrap() == [255, 255, 255]).count();
        let black = label_box.filter(|&(x, y)| *p.get(x, y).unwrap() == [0, 0, 0]).count();
        assert!(white > 50 && black > 300, "white {white}, black {black}");
    }
}
