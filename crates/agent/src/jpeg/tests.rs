use super::*;

/// A fixed-seed xorshift generator (tests need no crate for this).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// A rendered-like image: smooth gradients, a few flat rectangles with hard edges, and
/// text-like detail (thin dark strokes on a light box).
fn rendered(width: usize, height: usize) -> Vec<u8> {
    let mut rgb = Vec::with_capacity(width * height * 3);
    for y in 0..height {
        for x in 0..width {
            let (fx, fy) = (x as f64 / width as f64, y as f64 / height as f64);
            let mut p = [
                (60.0 + 150.0 * fx) as u8,
                (90.0 + 120.0 * fy) as u8,
                (200.0 - 100.0 * fx * fy) as u8,
            ];
            if (x / 37 + y / 29) % 5 == 0 {
                p = [180, 40, 30];
            }
            let (tx, ty) = (x % 64, y % 48);
            if (8..56).contains(&tx) && (8..24).contains(&ty) {
                p = [235, 235, 225];
                // Strokes 1–2 px wide, like glyphs.
                let glyph = (x / 6 * 7 + y / 8 * 13) % 11;
                if (tx % 6 == glyph % 3 || ty % 8 == glyph % 5) && glyph > 2 {
                    p = [20, 20, 30];
                }
            }
            rgb.extend_from_slice(&p);
        }
    }
    rgb
}

fn decode(jpeg: &[u8]) -> image::RgbImage {
    image::load_from_memory_with_format(jpeg, image::ImageFormat::Jpeg)
        .unwrap_or_else(|e| panic!("{e}"))
        .to_rgb8()
}

fn jpeg(rgb: &[u8], width: usize, height: usize, quality: u8, sampling: Sampling) -> Vec<u8> {
    let mut out = Vec::new();
    encode_with(&mut out, rgb, width as u32, height as u32, quality, sampling, 1)
        .unwrap_or_else(|e| panic!("{e}"));
    out
}

fn psnr_db(a: &[u8], b: &[u8]) -> f64 {
    let mse = a.iter().zip(b).map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2)).sum::<f64>()
        / a.len() as f64;
    10.0 * (255.0 * 255.0 / mse.max(1e-12)).log10()
}

/// The entropy-coded data after SOS, up to EOI.
fn scan_data(jpeg: &[u8]) -> &[u8] {
    let mut at = 2;
    while jpeg[at + 1] != 0xDA {
        at += 2 + usize::from(u16::from_be_bytes([jpeg[at + 2], jpeg[at + 3]]));
    }
    let start = at + 2 + usize::from(u16::from_be_bytes([jpeg[at + 2], jpeg[at + 3]]));
    &jpeg[start..jpeg.len() - 2]
}

#[test]
fn round_trips_over_many_sizes_qualities_and_samplings() {
    let mut rng = Rng(0x5EED_1234_ABCD_0001);
    let mut sizes = vec![(1, 1), (7, 9), (17, 15), (640, 480), (1, 33), (33, 1), (16, 16), (8, 8)];
    sizes.extend((0..24).map(|_| (1 + rng.below(70) as usize, 1 + rng.below(70) as usize)));
    for (i, &(w, h)) in sizes.iter().enumerate() {
        let rgb = rendered(w, h);
        for (quality, sampling) in [
            (1, Sampling::Subsampled),
            (50, Sampling::Subsampled),
            (85, Sampling::Subsampled),
            (100, Sampling::Subsampled),
            (1, Sampling::Full),
            (50, Sampling::Full),
            (85, Sampling::Full),
            (100, Sampling::Full),
        ] {
            // The big one only at the qualities the clients use.
            if w * h > 100_000 && quality != 85 {
                continue;
            }
            let encoded = jpeg(&rgb, w, h, quality, sampling);
            let decoded = decode(&encoded);
            assert_eq!((decoded.width() as usize, decoded.height() as usize), (w, h), "#{i}");
            if quality == 100 && sampling == Sampling::Full {
                let psnr = psnr_db(&rgb, decoded.as_raw());
                assert!(psnr > 38.0, "{w}×{h} q{quality} {sampling:?}: {psnr:.1} dB");
            }
        }
    }
}

#[test]
fn uniform_grey_has_the_known_scan_and_decodes_exactly() {
    // Y = 200 (level-shifted 72) everywhere: DC = 72 × 8 / 16 = 36 in the first luma block,
    // differences 0 after; chroma 128, DC 0. Bits: 1110 100100 (DC category 6, value 36), 1010
    // (EOB), then 3 × (00 1010) for the other luma blocks, 00 00 for Cb and for Cr.
    let rgb = [200u8; 16 * 16 * 3];
    let encoded = jpeg(&rgb, 16, 16, 50, Sampling::Subsampled);
    assert_eq!(scan_data(&encoded), [0xE9, 0x28, 0xA2, 0x8A, 0x00]);
    assert!(decode(&encoded).as_raw().iter().all(|&v| v == 200));
}

#[test]
fn quality_50_writes_the_annex_k_tables_in_zigzag_order() {
    let encoded = jpeg(&[0u8; 3], 1, 1, 50, Sampling::Subsampled);
    let dqt = encoded.windows(2).position(|m| m == [0xFF, 0xDB]).unwrap_or(0);
    assert!(dqt > 0);
    assert_eq!(encoded[dqt + 2..dqt + 4], [0, 132]);
    assert_eq!(encoded[dqt + 4], 0);
    assert_eq!(encoded[dqt + 5..dqt + 13], [16, 11, 12, 14, 12, 10, 16, 14]);
    assert_eq!(encoded[dqt + 69], 1);
    assert_eq!(encoded[dqt + 70..dqt + 78], [17, 18, 18, 24, 21, 24, 47, 26]);
    for (k, &i) in tables::ZIGZAG.iter().enumerate() {
        assert_eq!(encoded[dqt + 5 + k], tables::LUMA_QUANT[i]);
        assert_eq!(encoded[dqt + 70 + k], tables::CHROMA_QUANT[i]);
    }
    // Quality scaling: 100 is all ones, 1 is all 255 but for the few entries below 255 / 50.
    assert_eq!(tables::scaled_quant(&tables::LUMA_QUANT, 100), [1; 64]);
    assert_eq!(tables::scaled_quant(&tables::CHROMA_QUANT, 1), [255; 64]);
    assert_eq!(tables::scaled_quant(&tables::LUMA_QUANT, 75)[0], 8);
}

#[test]
fn strips_give_the_bytes_of_one_pass() {
    // MCU rows: 203 px → 13 (4:2:0) or 26 (4:4:4); 192 px → 12 or 24; 17 px → 2 or 3.
    for (w, h) in [(100usize, 203usize), (37, 192), (21, 17)] {
        let rgb = rendered(w, h);
        for quality in [85, 95] {
            let mut one = Vec::new();
            encode(&mut one, &rgb, w as u32, h as u32, quality, 1)
                .unwrap_or_else(|e| panic!("{e}"));
            for strips in [2, 3, 4, 50] {
                let mut many = Vec::new();
                encode(&mut many, &rgb, w as u32, h as u32, quality, strips)
                    .unwrap_or_else(|e| panic!("{e}"));
                assert!(one == many, "{w}×{h} quality {quality}, {strips} strips");
            }
        }
    }
}

#[test]
fn a_restart_marker_follows_every_mcu_row_numbered_mod_8() {
    let (w, h) = (40usize, 16 * 19 + 5); // 20 MCU rows at 4:2:0
    let encoded = jpeg(&rendered(w, h), w, h, 85, Sampling::Subsampled);
    let dri = encoded.windows(2).position(|m| m == [0xFF, 0xDD]).unwrap_or(0);
    assert_eq!(encoded[dri + 2..dri + 6], [0, 4, 0, 3], "interval: 3 MCUs");
    let markers: Vec<u8> = scan_data(&encoded)
        .windows(2)
        .filter(|m| m[0] == 0xFF && m[1] != 0)
        .map(|m| m[1])
        .collect();
    let expected: Vec<u8> = (0..19).map(|j| 0xD0 + (j % 8) as u8).collect();
    assert_eq!(markers, expected);
}

#[test]
fn invalid_sizes_are_errors() {
    let mut out = Vec::new();
    for (w, h) in [(0, 1), (1, 0), (65_536, 1), (1, 65_536)] {
        let rgb = vec![0u8; w as usize * h as usize * 3];
        assert_eq!(
            encode(&mut out, &rgb, w, h, 85, 1),
            Err(JpegError::Size { width: w, height: h })
        );
    }
    assert!(matches!(
        encode(&mut out, &[0u8; 5], 1, 2, 85, 1),
        Err(JpegError::BufferLength { expected: 6, actual: 5, .. })
    ));
    assert!(out.is_empty());
}

#[test]
fn a_65535_pixel_wide_image_encodes() {
    let (w, h) = (65_535usize, 2usize);
    let rgb = rendered(w, h);
    let decoded = decode(&jpeg(&rgb, w, h, 85, Sampling::Subsampled));
    assert_eq!((decoded.width(), decoded.height()), (65_535, 2));
}

#[test]
fn quality_and_size_match_jpeg_encoder() {
    let (w, h) = (320usize, 240usize);
    let rgb = rendered(w, h);
    for quality in [50, 85, 95] {
        let ours = jpeg(
            &rgb,
            w,
            h,
            quality,
            if quality < 90 { Sampling::Subsampled } else { Sampling::Full },
        );
        let mut theirs = Vec::new();
        jpeg_encoder::Encoder::new(&mut theirs, quality)
            .encode(&rgb, w as u16, h as u16, jpeg_encoder::ColorType::Rgb)
            .unwrap_or_else(|e| panic!("{e}"));
        let (psnr_ours, psnr_theirs) =
            (psnr_db(&rgb, decode(&ours).as_raw()), psnr_db(&rgb, decode(&theirs).as_raw()));
        assert!(
            psnr_ours >= psnr_theirs - 0.5,
            "q{quality}: {psnr_ours:.2} dB vs jpeg-encoder's {psnr_theirs:.2} dB"
        );
        let ratio = ours.len() as f64 / theirs.len() as f64;
        assert!(
            (0.85..=1.15).contains(&ratio),
            "q{quality}: {} bytes vs jpeg-encoder's {}",
            ours.len(),
            theirs.len()
        );
    }
}
