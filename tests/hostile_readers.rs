//! Hostile and careless inputs to the readers (issue: hardening): resource limits on declared
//! and streamed sizes, PLY tristrips, UTF-8 byte order marks, the comma form of `--axis`,
//! `--resample` factors that do not divide the grid. Each case pins exit code, message, files
//! left and peak memory (the harness asserts ≤ 256 MB).

mod common;
use common::*;
use std::io::Write;
use std::path::{Path, PathBuf};

fn write(d: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = d.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// A `rows × cols` text scan of a cylinder of radius 10.
fn cylinder_text(rows: usize, cols: usize) -> String {
    let row = vec!["10"; cols].join(" ");
    (0..rows).map(|_| format!("{row}\n")).collect()
}

/// A sparse file: `head` then zeros up to `len` bytes (no disk space used).
fn sparse(d: &Path, name: &str, head: &[u8], len: u64) -> PathBuf {
    let p = d.join(name);
    let mut f = std::fs::File::create(&p).unwrap();
    f.write_all(head).unwrap();
    f.set_len(len).unwrap();
    p
}

/// A FIFO at `d/name` fed by a thread with `head` once and then `chunk` forever (until the
/// reader closes it).
fn fifo(d: &Path, name: &str, head: Vec<u8>, chunk: Vec<u8>) -> PathBuf {
    let p = d.join(name);
    let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo(3) on a NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0, "mkfifo");
    let q = p.clone();
    std::thread::spawn(move || {
        let Ok(mut f) = std::fs::OpenOptions::new().write(true).open(&q) else { return };
        if f.write_all(&head).is_err() {
            return;
        }
        while !chunk.is_empty() && f.write_all(&chunk).is_ok() {}
    });
    p
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

/// A 16-bit grayscale PNG header declaring `w × h`, with a stub of data.
fn png_declaring(w: u32, h: u32) -> Vec<u8> {
    let chunk = |out: &mut Vec<u8>, kind: &[u8], data: &[u8]| {
        out.extend((data.len() as u32).to_be_bytes());
        let body = [kind, data].concat();
        out.extend(&body);
        out.extend(crc32(&body).to_be_bytes());
    };
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let ihdr: Vec<u8> = [w.to_be_bytes(), h.to_be_bytes()].concat().into_iter().chain([16, 0, 0, 0, 0]).collect();
    chunk(&mut out, b"IHDR", &ihdr);
    chunk(&mut out, b"IDAT", &[0x78, 0x01, 0x01, 0x01, 0x00, 0xFE, 0xFF, 0x00]);
    chunk(&mut out, b"IEND", &[]);
    out
}

/// A complete, valid 16-bit grayscale PNG of `w × h` (a cylinder: every pixel 1000).
fn png_real(w: u32, h: u32) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Sixteen);
        let mut wr = enc.write_header().unwrap();
        let px: Vec<u8> = std::iter::repeat_n(1000u16.to_be_bytes(), (w * h) as usize).flatten().collect();
        wr.write_image_data(&px).unwrap();
    }
    out
}

/// A little-endian 16-bit grayscale TIFF header declaring `w × h`.
fn tiff_declaring(w: u32, h: u32) -> Vec<u8> {
    let mut t = b"II*\0".to_vec();
    t.extend(8u32.to_le_bytes());
    let entries: [(u16, u16, u32); 8] = [(256, 4, w), (257, 4, h), (258, 3, 16), (259, 3, 1), (262, 3, 1), (273, 4, 0), (278, 4, h), (279, 4, 4)];
    let data_off = 8 + 2 + 12 * entries.len() as u32 + 4;
    t.extend((entries.len() as u16).to_le_bytes());
    for (tag, ty, v) in entries {
        t.extend(tag.to_le_bytes());
        t.extend(ty.to_le_bytes());
        t.extend(1u32.to_le_bytes());
        let v = if tag == 273 { data_off } else { v };
        if ty == 3 {
            t.extend((v as u16).to_le_bytes());
            t.extend([0, 0]);
        } else {
            t.extend(v.to_le_bytes());
        }
    }
    t.extend(0u32.to_le_bytes());
    t.extend([0, 1, 0, 2]);
    t
}

/// The unit cube as PLY triangle strips (walls, restart, top, restart, bottom), the form of
/// the classic Igea head file.
fn cube_strips(binary: bool) -> Vec<u8> {
    let corners = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.], [0., 0., 1.], [1., 0., 1.], [1., 1., 1.], [0., 1., 1.]];
    let strip: [i32; 20] = [4, 0, 5, 1, 6, 2, 7, 3, 4, 0, -1, 4, 5, 7, 6, -1, 0, 3, 1, 2];
    let fmt = if binary { "binary_little_endian" } else { "ascii" };
    let mut b = format!("ply\nformat {fmt} 1.0\ncomment Igea-style strips\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n").into_bytes();
    if binary {
        for p in corners {
            for x in p {
                b.extend((x as f32).to_le_bytes());
            }
        }
        b.extend((strip.len() as i32).to_le_bytes());
        for i in strip {
            b.extend(i.to_le_bytes());
        }
    } else {
        for p in corners {
            b.extend(format!("{} {} {}\n", p[0], p[1], p[2]).bytes());
        }
        b.extend(format!("{} {}\n", strip.len(), strip.map(|i| i.to_string()).join(" ")).bytes());
    }
    b
}

/// A turntable-like point cloud: points on a cylinder of radius 10 about z, 0 ≤ z < 20.
fn cylinder_cloud(n: usize) -> String {
    (0..n)
        .map(|k| {
            let t = (k as f64 * 0.618_033_988_75).fract() * std::f64::consts::TAU;
            let z = (k as f64 * 0.414_213_562).fract() * 20.0;
            format!("{} {} {}\n", 10.0 * t.cos(), 10.0 * t.sin(), z)
        })
        .collect()
}

// ---------- declared sizes above the limits ----------

#[test]
fn images_declaring_huge_sizes_are_refused_from_the_header() {
    let d = tmpdir("hr-images");
    write(&d, "big.png", png_declaring(16384, 16384));
    Case::new("png-declares-16384x16384", &d, &["reconstruct", "big.png", "-o", "out.stl"], 2)
        .says(&["big.png: PNG image 16384×16384 has 268435456 samples, more than the limit of 4194304 (raise it with --max-samples)"])
        .leaves_none(&["out.stl"])
        .check();
    // The second file: a real, complete 4096×2048 PNG of a few kilobytes.
    let real = png_real(4096, 2048);
    assert!(real.len() < 200_000, "{} bytes", real.len());
    write(&d, "wide.png", real);
    Case::new("png-real-4096x2048", &d, &["reconstruct", "wide.png", "-o", "out.stl"], 2)
        .says(&["PNG image 4096×2048 has 8388608 samples, more than the limit of 4194304", "--max-samples"])
        .leaves_none(&["out.stl"])
        .check();
    Case::new("png-import-declares-huge", &d, &["import", "big.png", "-o", "s.npy"], 2).says(&["268435456 samples"]).leaves_none(&["s.npy", "s.json"]).check();
    write(&d, "big.tif", tiff_declaring(20000, 30000));
    Case::new("tiff-declares-20000x30000", &d, &["import", "big.tif", "-o", "s.npy"], 2)
        .says(&["big.tif: TIFF image 20000×30000 has 600000000 samples, more than the limit of 4194304 (raise it with --max-samples)"])
        .leaves_none(&["s.npy", "s.json"])
        .check();
}

#[test]
fn big_npy_is_refused_by_size_then_by_shape_before_its_data_is_read() {
    let d = tmpdir("hr-npy");
    let header = npy("<f8", "(30000, 30000)", &[]);
    sparse(&d, "big.npy", &header, header.len() as u64 + 7_200_000_000);
    Case::new("npy-7gb-over-byte-limit", &d, &["reconstruct", "big.npy", "-o", "out.stl"], 2)
        .says(&["big.npy: file has 7200000128 bytes, more than the limit of 536870912 (raise it with --max-bytes)"])
        .leaves_none(&["out.stl"])
        .check();
    Case::new("npy-7gb-max-bytes-raised", &d, &["reconstruct", "big.npy", "--max-bytes", "8G", "-o", "out.stl"], 2)
        .says(&["big.npy: header: shape (30000, 30000) has 900000000 samples, more than the limit of 4194304 (raise it with --max-samples)"])
        .leaves_none(&["out.stl"])
        .check();
}

#[test]
fn mesh_headers_above_the_limits_are_refused_before_reading() {
    let d = tmpdir("hr-mesh-headers");
    // 3 vertices, 20 M faces declared; the face data is a 260 MB hole in a sparse file.
    let mut h = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 20000000\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    h.extend([0u8; 36]);
    sparse(&d, "faces.ply", &h, h.len() as u64 + 13 * 20_000_000);
    Case::new("ply-declares-20m-faces", &d, &["check", "faces.ply"], 2)
        .says(&["faces.ply: header declares 20000000 faces, more than the limit of 16777216 (raise it with --max-faces)"])
        .check();
    let mut stl = vec![b' '; 80];
    stl.extend(20_000_000u32.to_le_bytes());
    sparse(&d, "tris.stl", &stl, 84 + 50 * 20_000_000);
    Case::new("stl-declares-20m-triangles", &d, &["check", "tris.stl", "--max-bytes", "2G"], 2)
        .says(&["tris.stl: binary STL header declares 20000000 faces, more than the limit of 16777216 (raise it with --max-faces)"])
        .check();
    write(&d, "t.off", "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n");
    Case::new("off-faces-over-flag", &d, &["watermark", "read", "t.off", "--max-faces", "3"], 2)
        .says(&["t.off: line 2: header declares 4 faces, more than the limit of 3 (raise it with --max-faces)"])
        .check();
    Case::new("off-vertices-over-flag", &d, &["scan", "t.off", "--rows", "4", "--cols", "8", "--max-vertices", "3", "-o", "s.npy"], 2)
        .says(&["header declares 4 vertices, more than the limit of 3 (raise it with --max-vertices)"])
        .leaves_none(&["s.npy", "s.json", "s.frame.json"])
        .check();
}

#[test]
fn scanner_files_above_the_sample_limit() {
    let d = tmpdir("hr-scanner-files");
    let mut cyb = b"Cyberware Digitizer Data\nNAME=t\nSPACE=CYLINDRICAL\nNLG=40\nLGINCR=157080\nNLT=40\nLTINCR=1000\nRSHIFT=0\nDATA=\n".to_vec();
    cyb.extend(std::iter::repeat_n(1000i16.to_be_bytes(), 1600).flatten());
    write(&d, "head.cyb", &cyb);
    Case::new("cyberware-over-max-samples", &d, &["reconstruct", "head.cyb", "--max-samples", "1000", "-o", "out.ply"], 2)
        .says(&["head.cyb: header: NLT×NLG 40×40 has 1600 samples, more than the limit of 1000 (raise it with --max-samples)"])
        .leaves_none(&["out.ply"])
        .check();
    Case::new("cyberware-max-samples-raised", &d, &["reconstruct", "head.cyb", "--max-samples", "1600", "-o", "head.ply"], 0).leaves(&["head.ply"]).check();
    let pts = cylinder_cloud(100);
    let pcd = format!("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100\nHEIGHT 1\nPOINTS 100\nDATA ascii\n{pts}");
    write(&d, "c.pcd", pcd);
    Case::new("pcd-points-over-max-vertices", &d, &["import", "c.pcd", "--max-vertices", "99", "-o", "s.npy"], 2)
        .says(&["c.pcd: header: POINTS declares 100 vertices, more than the limit of 99 (raise it with --max-vertices)"])
        .leaves_none(&["s.npy", "s.json"])
        .check();
    write(&d, "c.xyz", cylinder_cloud(5000));
    Case::new("cloud-bins-over-max-samples", &d, &["import", "c.xyz", "--theta-step", "1", "--z-step", "0.1", "--max-samples", "10000", "-o", "s.npy"], 2)
        .says(&["binning gives 200×360 samples, more than the limit of 10000", "--max-samples"])
        .leaves_none(&["s.npy", "s.json"])
        .check();
    write(&d, "s.txt", cylinder_text(40, 40));
    Case::new("text-over-max-samples", &d, &["reconstruct", "s.txt", "--max-samples", "1599", "-o", "out.ply"], 2)
        .says(&["s.txt: text matrix has more than 1599 samples, the limit (raise it with --max-samples)"])
        .leaves_none(&["out.ply"])
        .check();
    Case::new("text-max-samples-exact", &d, &["reconstruct", "s.txt", "--max-samples", "1600", "-o", "s.ply"], 0).leaves(&["s.ply"]).check();
    Case::new("scan-grid-over-max-samples", &d, &["scan", "s.ply", "--rows", "100000", "--cols", "100000", "-o", "v.npy"], 1)
        .says(&["--rows × --cols 100000×100000 has 10000000000 samples, more than the limit of 4194304 (raise it with --max-samples)"])
        .leaves_none(&["v.npy", "v.json", "v.frame.json"])
        .check();
    Case::new("max-samples-not-a-count", &d, &["reconstruct", "s.txt", "--max-samples", "lots", "-o", "out2.ply"], 1)
        .says(&["'lots' is not a count"])
        .leaves_none(&["out2.ply"])
        .check();
}

// ---------- unbounded inputs ----------

#[test]
fn dev_zero_is_refused_from_its_first_bytes() {
    let d = tmpdir("hr-dev-zero");
    if !Path::new("/dev/zero").exists() {
        eprintln!("SKIPPED: no /dev/zero");
        return;
    }
    write(&d, "s.txt", cylinder_text(4, 8));
    Case::new("dev-zero-reconstruct", &d, &["reconstruct", "/dev/zero", "-o", "out.stl"], 2)
        .says(&["/dev/zero line 1: byte 1 is the control character 0x00: binary data, not a text matrix"])
        .leaves_none(&["out.stl"])
        .check();
    Case::new("dev-zero-check", &d, &["check", "/dev/zero"], 2).says(&["/dev/zero: format is not recognised from content or extension"]).check();
    Case::new("dev-zero-scan-mesh", &d, &["scan", "/dev/zero", "--rows", "4", "--cols", "8", "-o", "v.npy"], 2).says(&["format is not recognised"]).leaves_none(&["v.npy"]).check();
    Case::new("dev-zero-as-png", &d, &["import", "/dev/zero", "--format", "png", "-o", "v.npy"], 2).says(&["/dev/zero: PNG decoding failed"]).leaves_none(&["v.npy"]).check();
    Case::new("dev-zero-as-npy", &d, &["reconstruct", "/dev/zero", "--format", "npy", "-o", "out.stl"], 2).says(&["does not start with the NPY magic"]).leaves_none(&["out.stl"]).check();
    Case::new("dev-zero-as-cloud", &d, &["import", "/dev/zero", "--format", "ply", "-o", "v.npy"], 2).says(&["expected 'ply'"]).leaves_none(&["v.npy"]).check();
    Case::new("dev-zero-as-sidecar", &d, &["reconstruct", "s.txt", "--meta", "/dev/zero", "-o", "out.stl"], 2)
        .says(&["/dev/zero line 1, column 1:"])
        .leaves_none(&["out.stl"])
        .check();
}

#[test]
fn huge_and_endless_text_is_cut_off() {
    let d = tmpdir("hr-endless");
    sparse(&d, "huge.txt", b"1 2 3\n", 10 << 30);
    Case::new("text-10gb-over-byte-limit", &d, &["reconstruct", "huge.txt", "-o", "out.stl"], 2)
        .says(&["huge.txt: file has 10737418240 bytes, more than the limit of 536870912 (raise it with --max-bytes)"])
        .leaves_none(&["out.stl"])
        .check();
    // A FIFO of endless valid rows: the streaming parser stops at the sample limit (32 MB).
    fifo(&d, "rows.txt", Vec::new(), b"1 1 1 1 1 1 1 1\n".repeat(512));
    Case::new("fifo-endless-rows", &d, &["reconstruct", "rows.txt", "-o", "out.stl"], 2)
        .says(&["rows.txt: text matrix has more than 4194304 samples, the limit (raise it with --max-samples)"])
        .leaves_none(&["out.stl"])
        .check();
    // Endless blanks hold nothing but still end at the byte limit.
    fifo(&d, "blank.txt", Vec::new(), vec![b' '; 1 << 16]);
    Case::new("fifo-endless-blanks", &d, &["reconstruct", "blank.txt", "--max-bytes", "16M", "-o", "out.stl"], 2)
        .says(&["blank.txt: input has more than 16777216 bytes, the limit (raise it with --max-bytes)"])
        .leaves_none(&["out.stl"])
        .check();
    // Digits with no separator: one token, refused after 1 KiB.
    fifo(&d, "digits.txt", Vec::new(), vec![b'7'; 1 << 16]);
    Case::new("fifo-endless-token", &d, &["reconstruct", "digits.txt", "-o", "out.stl"], 2).says(&["digits.txt line 1 field 1:", "is not a number"]).leaves_none(&["out.stl"]).check();
    // A mesh stream is held in memory up to the byte limit (here lowered), then refused.
    fifo(&d, "endless.obj", Vec::new(), b"v 0 0 0\n".repeat(8192));
    Case::new("fifo-endless-obj", &d, &["check", "endless.obj", "--max-bytes", "64M"], 2)
        .says(&["endless.obj: input has more than 67108864 bytes, the limit (raise it with --max-bytes)"])
        .check();
    // An NPY stream whose header declares more than the limit is refused before its data.
    fifo(&d, "wide.npy", npy("<f8", "(2048, 4096)", &[]), vec![0; 1 << 16]);
    Case::new("fifo-npy-over-max-samples", &d, &["reconstruct", "wide.npy", "-o", "out.stl"], 2)
        .says(&["wide.npy: header: shape (2048, 4096) has 8388608 samples, more than the limit of 4194304 (raise it with --max-samples)"])
        .leaves_none(&["out.stl"])
        .check();
    let mut v2 = b"\x93NUMPY\x02\x00".to_vec();
    v2.extend(u32::MAX.to_le_bytes());
    fifo(&d, "long-header.npy", v2, vec![b' '; 1 << 16]);
    Case::new("fifo-npy-4gb-header", &d, &["reconstruct", "long-header.npy", "-o", "out.stl"], 2)
        .says(&["long-header.npy header: header length 4294967295 is more than 65535 bytes"])
        .leaves_none(&["out.stl"])
        .check();
    // A binary STL stream is read no further than its declared size.
    let mut stl = vec![b' '; 80];
    stl.extend(1u32.to_le_bytes());
    stl.extend([0u8; 50]);
    fifo(&d, "long.stl", stl, vec![0; 1 << 16]);
    Case::new("fifo-stl-longer-than-declared", &d, &["check", "long.stl"], 2).says(&["long.stl header: declares 1 triangles, which needs 134 bytes, but the stream goes on past that"]).check();
}

#[test]
fn a_fifo_scan_keeps_its_first_bytes() {
    // The format is recognised from the first bytes of the same open: a FIFO's bytes can be
    // read once only (the reader used to open twice and lose the head).
    let d = tmpdir("hr-fifo-once");
    let text = cylinder_text(40, 64);
    assert!(text.len() > 4096);
    fifo(&d, "scan.txt", text.into_bytes(), Vec::new());
    let o = Case::new("fifo-text-scan", &d, &["reconstruct", "scan.txt", "-o", "out.ply"], 0).leaves(&["out.ply"]).check();
    assert!(o.stdout.contains("40×64"), "{}", o.stdout);
}

// ---------- tristrips, byte order marks ----------

#[test]
fn tristrip_ply_is_checked_and_scanned() {
    let d = tmpdir("hr-tristrips");
    write(&d, "cube.ply", cube_strips(false));
    write(&d, "cubeb.ply", cube_strips(true));
    for (name, file) in [("tristrips-ascii-check", "cube.ply"), ("tristrips-binary-check", "cubeb.ply")] {
        let o = Case::new(name, &d, &["check", file], 0).check();
        assert!(o.stdout.contains("Solid — 8 vertices, 18 edges, 12 faces"), "{}", o.stdout);
        assert!(o.stdout.contains("volume 1,") || o.stdout.contains("volume 1.0000000"), "{}", o.stdout);
    }
    let o = Case::new("tristrips-scan", &d, &["scan", "cubeb.ply", "--rows", "8", "--cols", "16", "-o", "s.npy"], 0).leaves(&["s.npy", "s.json", "s.frame.json"]).check();
    assert!(o.stdout.contains("128 hits, 0 misses"), "{}", o.stdout);
}

#[test]
fn byte_order_marks_are_accepted() {
    let d = tmpdir("hr-bom");
    write(&d, "s.txt", format!("\u{feff}{}", cylinder_text(6, 16)));
    write(&d, "s.json", "\u{feff}{\"units\": \"cm\", \"z_step\": 2}\n");
    let o = Case::new("bom-text-and-sidecar", &d, &["reconstruct", "s.txt", "-o", "out.ply"], 0).leaves(&["out.ply"]).check();
    assert!(o.stdout.contains("6×16") && o.stdout.contains("cm³"), "{}", o.stdout);
    write(&d, "t.obj", "\u{feff}# tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n");
    let o = Case::new("bom-obj-check", &d, &["check", "t.obj"], 0).check();
    assert!(o.stdout.contains("Solid"), "{}", o.stdout);
    write(&d, "t.off", "\u{feff}OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n3 0 3 2\n");
    let o = Case::new("bom-off-check", &d, &["check", "t.off"], 0).check();
    assert!(o.stdout.contains("Solid"), "{}", o.stdout);
    let facet = |a: [f32; 3], b: [f32; 3], c: [f32; 3]| format!("facet normal 0 0 0\n outer loop\n  vertex {} {} {}\n  vertex {} {} {}\n  vertex {} {} {}\n endloop\nendfacet\n", a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]);
    let p = [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.], [0., 0., 1.]];
    let stl = format!("\u{feff}solid t\n{}{}{}{}endsolid t\n", facet(p[0], p[2], p[1]), facet(p[0], p[1], p[3]), facet(p[1], p[2], p[3]), facet(p[0], p[3], p[2]));
    write(&d, "t.stl", stl);
    let o = Case::new("bom-ascii-stl-check", &d, &["check", "t.stl"], 0).check();
    assert!(o.stdout.contains("Solid"), "{}", o.stdout);
}

// ---------- --axis, --resample ----------

#[test]
fn axis_takes_the_comma_form_everywhere() {
    let d = tmpdir("hr-axis");
    write(&d, "c.xyz", cylinder_cloud(4000));
    write(&d, "cube.ply", cube_strips(false));
    for (name, args) in [
        ("axis-import-equals-comma", vec!["import", "c.xyz", "--axis=0,0,0,0,0,1", "-o", "a.npy"]),
        ("axis-import-space-comma", vec!["import", "c.xyz", "--axis", "0,0,0,0,0,1", "-o", "b.npy"]),
        ("axis-import-direction-only", vec!["import", "c.xyz", "--axis", "0,0,1", "-o", "c.npy"]),
        ("axis-import-negative", vec!["import", "c.xyz", "--axis", "-0,0,0,0,0,-1", "-o", "e.npy"]),
        ("axis-reconstruct-equals-comma", vec!["reconstruct", "c.xyz", "--axis=0,0,0,0,0,1", "-o", "d.ply"]),
        ("axis-scan-equals-comma", vec!["scan", "cube.ply", "--axis=0.5,0.5,0,0,0,1", "--rows", "4", "--cols", "8", "-o", "s1.npy"]),
        ("axis-scan-space-comma", vec!["scan", "cube.ply", "--axis", "0.5,0.5,0,0,0,1", "--rows", "4", "--cols", "8", "-o", "s2.npy"]),
        ("axis-scan-direction-only", vec!["scan", "cube.ply", "--axis=0,0,1", "--rows", "4", "--cols", "8", "-o", "s3.npy"]),
    ] {
        let out = args[args.len() - 1];
        Case::new(name, &d, &args, 0).leaves(&[out]).check();
    }
    // The same axis, three spellings: the same scan.
    assert_eq!(std::fs::read(d.join("a.npy")).unwrap(), std::fs::read(d.join("b.npy")).unwrap());
    assert_eq!(std::fs::read(d.join("a.npy")).unwrap(), std::fs::read(d.join("c.npy")).unwrap());
    assert_eq!(std::fs::read(d.join("s1.npy")).unwrap(), std::fs::read(d.join("s2.npy")).unwrap());
    assert_eq!(std::fs::read(d.join("s1.npy")).unwrap(), std::fs::read(d.join("s3.npy")).unwrap());
    Case::new("axis-import-two-numbers", &d, &["import", "c.xyz", "--axis", "1,2", "-o", "f.npy"], 1)
        .says(&["--axis: expected 3 or 6 finite comma-separated numbers, got '1,2'"])
        .leaves_none(&["f.npy", "f.json"])
        .check();
    Case::new("axis-scan-not-a-number", &d, &["scan", "cube.ply", "--axis", "0,0,z", "--rows", "4", "--cols", "8", "-o", "s4.npy"], 1)
        .says(&["--axis: 'z' is not a number"])
        .leaves_none(&["s4.npy"])
        .check();
}

#[test]
fn resample_factors_that_do_not_divide_the_grid() {
    let d = tmpdir("hr-resample");
    // 11 rows by 4 (a partial last block of 3 rows), a 32-column sector by 3 (partial: 2).
    write(&d, "sector.txt", cylinder_text(11, 32));
    let o = Case::new("resample-partial-blocks-average", &d, &["reconstruct", "sector.txt", "--closure", "sector", "--theta-step", "2", "--resample", "3,4", "-o", "a.ply"], 0).leaves(&["a.ply"]).check();
    assert!(o.stdout.contains("3×11 sector"), "{}", o.stdout);
    let o = Case::new("resample-partial-blocks-pick", &d, &["reconstruct", "sector.txt", "--closure", "sector", "--theta-step", "2", "--resample", "3,4", "--resample-mode", "pick", "-o", "p.ply"], 0)
        .leaves(&["p.ply"])
        .check();
    assert!(o.stdout.contains("3×11 sector"), "{}", o.stdout);
    // A full turn: rows may be partial, the angle factor must divide the columns.
    write(&d, "turn.txt", cylinder_text(10, 30));
    let o = Case::new("resample-full-turn-partial-rows", &d, &["reconstruct", "turn.txt", "--resample", "3,3", "-o", "t.ply"], 0).leaves(&["t.ply"]).check();
    assert!(o.stdout.contains("3×10 full"), "{}", o.stdout);
    Case::new("resample-full-turn-seam", &d, &["reconstruct", "turn.txt", "--resample", "4,3", "-o", "u.ply"], 1)
        .says(&["30 is not a multiple of 4, and the seam would get a shorter step (factors near 4 that divide 30: 3, 5)"])
        .leaves_none(&["u.ply"])
        .check();
}
