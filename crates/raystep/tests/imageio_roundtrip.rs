//! File operations of `raystep::imageio`: atomic PNG writing and tolerant reading.

use std::fs;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};

use raystep::imageio::{ImageError, Rgb8Image, read_png, write_png_atomic};

/// A fresh directory under the system temp dir, removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new(test: &str) -> Scratch {
        static N: AtomicU32 = AtomicU32::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos();
        let dir = std::env::temp_dir().join(format!(
            "raystep-imageio-{test}-{}-{}-{nanos}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Sorted names of the entries in the directory.
    fn entries(&self) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        names
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// A non-square image in which every pixel differs, so swapped axes or flipped rows show.
fn gradient(width: u32, height: u32) -> Rgb8Image {
    let mut img = Rgb8Image::new(width, height);
    for y in 0..height {
        for x in 0..width {
            img.set(
                x,
                y,
                [(x * 30) as u8, (y * 40) as u8, (x * 7 + y * 11 + 1) as u8],
            );
        }
    }
    img
}

fn png_bytes(img: &Rgb8Image, dir: &Scratch) -> Vec<u8> {
    let p = dir.path("source.png");
    write_png_atomic(&p, img).unwrap();
    let bytes = fs::read(&p).unwrap();
    fs::remove_file(&p).unwrap();
    bytes
}

#[test]
fn write_then_read_round_trips() {
    let dir = Scratch::new("roundtrip");
    let target = dir.path("out.png");
    let img = gradient(7, 5);
    write_png_atomic(&target, &img).unwrap();
    assert_eq!(read_png(&target).unwrap(), img);
    // Only the target remains: the temporary file was renamed, not copied.
    assert_eq!(dir.entries(), vec!["out.png"]);
}

#[test]
fn row_zero_is_the_top_of_the_png() {
    let dir = Scratch::new("top");
    let target = dir.path("top.png");
    let mut img = Rgb8Image::new(2, 3);
    img.set(1, 0, [255, 0, 0]);
    img.set(0, 2, [0, 0, 255]);
    write_png_atomic(&target, &img).unwrap();
    // Check against the image crate's own idea of (x, y) with y = 0 at the top.
    let decoded = image::open(&target).unwrap().into_rgb8();
    assert_eq!(decoded.dimensions(), (2, 3));
    assert_eq!(decoded.get_pixel(1, 0).0, [255, 0, 0]);
    assert_eq!(decoded.get_pixel(0, 2).0, [0, 0, 255]);
    assert_eq!(decoded.get_pixel(0, 0).0, [0, 0, 0]);
}

#[test]
fn write_replaces_an_existing_file() {
    let dir = Scratch::new("replace");
    let target = dir.path("out.png");
    write_png_atomic(&target, &gradient(3, 3)).unwrap();
    let second = gradient(4, 2);
    write_png_atomic(&target, &second).unwrap();
    assert_eq!(read_png(&target).unwrap(), second);
    assert_eq!(dir.entries(), vec!["out.png"]);
}

#[test]
fn write_into_missing_directory_fails_and_creates_nothing() {
    let dir = Scratch::new("missing");
    let target = dir.path("no/such/dir/out.png");
    let err = write_png_atomic(&target, &gradient(2, 2)).unwrap_err();
    assert!(matches!(err, ImageError::Write { ref path, .. } if path == &target));
    let msg = err.to_string();
    assert!(
        msg.starts_with(&format!("cannot write '{}': ", target.display())),
        "{msg}"
    );
    assert!(msg.contains("does not exist"), "{msg}");
    assert!(!msg.contains('\n'));
    // Neither the directory nor any file was created.
    assert!(dir.entries().is_empty());
}

#[test]
fn write_below_a_regular_file_fails_and_leaves_it_alone() {
    let dir = Scratch::new("parentfile");
    let blocker = dir.path("plain.txt");
    fs::write(&blocker, b"keep me").unwrap();
    let target = blocker.join("out.png");
    let err = write_png_atomic(&target, &gradient(2, 2)).unwrap_err();
    assert!(err.to_string().contains("is not a directory"), "{err}");
    assert_eq!(fs::read(&blocker).unwrap(), b"keep me");
    assert_eq!(dir.entries(), vec!["plain.txt"]);
}

#[test]
fn failed_encoding_keeps_the_old_target_and_removes_the_temp_file() {
    let dir = Scratch::new("encodefail");
    let target = dir.path("out.png");
    let original = gradient(3, 2);
    write_png_atomic(&target, &original).unwrap();
    let before = fs::read(&target).unwrap();
    // A 0x3 image passes the buffer check (0 bytes needed), so the temporary file is created,
    // but the PNG encoder refuses a zero width.
    let err = write_png_atomic(&target, &Rgb8Image::new(0, 3)).unwrap_err();
    assert!(matches!(err, ImageError::Write { .. }), "{err}");
    assert!(err.to_string().contains("zero width"), "{err}");
    assert_eq!(fs::read(&target).unwrap(), before);
    assert_eq!(dir.entries(), vec!["out.png"]);
}

#[test]
fn failed_rename_removes_the_temp_file() {
    let dir = Scratch::new("renamefail");
    // The target is a non-empty directory: encoding succeeds, the rename over it fails.
    let target = dir.path("out.png");
    fs::create_dir(&target).unwrap();
    fs::write(target.join("inside"), b"x").unwrap();
    let err = write_png_atomic(&target, &gradient(2, 2)).unwrap_err();
    assert!(matches!(err, ImageError::Write { .. }), "{err}");
    assert!(target.is_dir());
    assert_eq!(fs::read(target.join("inside")).unwrap(), b"x");
    assert_eq!(dir.entries(), vec!["out.png"]);
}

#[test]
fn concurrent_writers_to_one_target_leave_one_complete_image() {
    let dir = Scratch::new("concurrent");
    let target = dir.path("out.png");
    let images: Vec<Rgb8Image> = (1..=8).map(|n| gradient(n, 9 - n)).collect();
    std::thread::scope(|s| {
        for img in &images {
            let target = &target;
            s.spawn(move || write_png_atomic(target, img).unwrap());
        }
    });
    let result = read_png(&target).unwrap();
    assert!(images.contains(&result));
    assert_eq!(dir.entries(), vec!["out.png"]);
}

#[test]
fn reading_a_missing_file_names_it() {
    let dir = Scratch::new("nofile");
    let target = dir.path("absent.png");
    let err = read_png(&target).unwrap_err();
    assert!(matches!(err, ImageError::Read { ref path, .. } if path == &target));
    let msg = err.to_string();
    assert!(
        msg.starts_with(&format!("cannot read '{}': ", target.display())),
        "{msg}"
    );
    assert!(
        msg.to_lowercase().contains("no such file") || msg.contains("cannot find"),
        "{msg}"
    );
}

#[test]
fn reading_random_bytes_is_a_clean_error() {
    let dir = Scratch::new("random");
    let target = dir.path("a.png");
    fs::write(&target, b"this is certainly not an image file at all").unwrap();
    let err = read_png(&target).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!("cannot read '{}': invalid PNG signature", target.display())
    );

    // Pseudo-random bytes (fixed LCG), with and without a valid PNG signature in front.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut noise = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 56) as u8
    };
    for len in [1usize, 7, 64, 1000] {
        let bytes: Vec<u8> = (0..len).map(|_| noise()).collect();
        fs::write(&target, &bytes).unwrap();
        assert!(read_png(&target).is_err(), "noise of length {len}");
        let mut signed = b"\x89PNG\r\n\x1a\n".to_vec();
        signed.extend_from_slice(&bytes);
        fs::write(&target, &signed).unwrap();
        assert!(read_png(&target).is_err(), "signed noise of length {len}");
    }
}

#[test]
fn reading_a_truncated_png_is_a_clean_error_at_every_length() {
    let dir = Scratch::new("truncated");
    let img = gradient(6, 4);
    let bytes = png_bytes(&img, &dir);
    let target = dir.path("cut.png");
    // The final 12 bytes are the IEND chunk; cutting into the image data or before must fail.
    for len in 0..bytes.len() - 12 {
        fs::write(&target, &bytes[..len]).unwrap();
        let err = read_png(&target).expect_err(&format!("truncated to {len} bytes"));
        let msg = err.to_string();
        assert!(msg.starts_with("cannot read '"), "{msg}");
        assert!(!msg.contains('\n'), "{msg}");
    }
    // Cutting only into IEND must not panic either; whatever decodes must be the real image.
    for len in bytes.len() - 12..bytes.len() {
        fs::write(&target, &bytes[..len]).unwrap();
        if let Ok(decoded) = read_png(&target) {
            assert_eq!(decoded, img);
        }
    }
}

#[test]
fn reading_converts_other_layouts_to_rgb8() {
    let dir = Scratch::new("formats");

    // RGBA: alpha is dropped, colour kept as stored.
    let rgba =
        image::RgbaImage::from_fn(3, 2, |x, y| image::Rgba([x as u8 * 50, y as u8 * 90, 7, 0]));
    let p = dir.path("rgba.png");
    rgba.save(&p).unwrap();
    let got = read_png(&p).unwrap();
    assert_eq!((got.width, got.height), (3, 2));
    assert_eq!(got.get(2, 1), [100, 90, 7]);

    // Grey: copied to all three channels.
    let grey = image::GrayImage::from_fn(2, 2, |x, y| image::Luma([(x + 2 * y) as u8 * 60]));
    let p = dir.path("grey.png");
    grey.save(&p).unwrap();
    let got = read_png(&p).unwrap();
    assert_eq!(got.get(1, 1), [180, 180, 180]);
    assert_eq!(got.get(0, 1), [120, 120, 120]);

    // 16-bit: scaled to 8 bits.
    let deep = image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(1, 1, |_, _| {
        image::Rgb([65535, 0, 257 * 128])
    });
    let p = dir.path("deep.png");
    deep.save(&p).unwrap();
    assert_eq!(read_png(&p).unwrap().get(0, 0), [255, 0, 128]);

    // BMP under a misleading .png name: recognised by content.
    let img = gradient(5, 3);
    let bmp = image::RgbImage::from_raw(5, 3, img.data.clone()).unwrap();
    let p = dir.path("really-a-bmp.png");
    bmp.save_with_format(&p, image::ImageFormat::Bmp).unwrap();
    assert_eq!(read_png(&p).unwrap(), img);
}
