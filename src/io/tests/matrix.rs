use crate::io::npy::{read_npy_bytes, read_npy_rgb, read_npy_rgb_bytes, write_npy, write_npy_to};
use crate::io::text::{parse_text_bytes, parse_text_matrix, read_text_matrix};
use crate::io::{Matrix, MatrixError};

/// Builds an NPY file with the given version, header text and data.
fn npy(major: u8, header: &str, data: &[u8]) -> Vec<u8> {
    let mut b = b"\x93NUMPY".to_vec();
    b.push(major);
    b.push(0);
    if major == 1 {
        b.extend_from_slice(&(header.len() as u16).to_le_bytes());
    } else {
        b.extend_from_slice(&(header.len() as u32).to_le_bytes());
    }
    b.extend_from_slice(header.as_bytes());
    b.extend_from_slice(data);
    b
}

fn sample() -> Matrix {
    Matrix { rows: 2, cols: 3, data: vec![1.0, f64::NAN, -2.5, 1e-300, 0.1, f64::INFINITY] }
}

fn same(a: &Matrix, b: &Matrix) {
    assert_eq!((a.rows, a.cols), (b.rows, b.cols));
    assert_eq!(a.data.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), b.data.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
}

#[test]
fn npy_write_layout_and_round_trip() {
    let mut b = Vec::new();
    write_npy_to(&mut b, &sample()).unwrap();
    let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
    assert_eq!((10 + hlen) % 64, 0);
    assert_eq!(b[10 + hlen - 1], b'\n');
    assert!(std::str::from_utf8(&b[10..10 + hlen]).unwrap().starts_with("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }"));
    assert_eq!(b.len(), 10 + hlen + 48);
    same(&sample(), &read_npy_bytes(&b).unwrap());

    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.npy");
    write_npy(&p, &sample()).unwrap();
    same(&sample(), &crate::io::npy::read_npy(&p).unwrap());
    let bad = Matrix { rows: 2, cols: 2, data: vec![1.0] };
    let q = dir.path().join("bad.npy");
    assert!(matches!(write_npy(&q, &bad).unwrap_err().inner(), MatrixError::InvalidMatrix { .. }));
    assert!(!q.exists());
}

#[test]
fn npy_dtypes_versions_and_orders() {
    let vals = [1.0f64, 2.0, 3.0, 4.0, 5.0, 6.0];
    let le8: Vec<u8> = vals.iter().flat_map(|v| v.to_le_bytes()).collect();
    let be8: Vec<u8> = vals.iter().flat_map(|v| v.to_be_bytes()).collect();
    let le4: Vec<u8> = vals.iter().flat_map(|v| (*v as f32).to_le_bytes()).collect();
    let be4: Vec<u8> = vals.iter().flat_map(|v| (*v as f32).to_be_bytes()).collect();
    let want = Matrix { rows: 2, cols: 3, data: vals.to_vec() };
    for (d, data) in [("<f8", &le8), (">f8", &be8), ("<f4", &le4), (">f4", &be4), ("=f8", &le8)] {
        for major in [1, 2, 3] {
            let h = format!("{{'descr':'{d}','fortran_order':False,'shape':(2,3)}}\n");
            assert_eq!(read_npy_bytes(&npy(major, &h, data)).unwrap(), want, "{d} v{major}");
        }
    }
    // Spaces, double quotes, trailing commas, key order.
    let h = "{ \"shape\" : ( 2 , 3 , ) , 'fortran_order' : False , 'descr' : '<f8' , }   \n";
    assert_eq!(read_npy_bytes(&npy(1, h, &le8)).unwrap(), want);
    // Fortran order: data is column-major.
    let col: Vec<u8> = [1.0f64, 4.0, 2.0, 5.0, 3.0, 6.0].iter().flat_map(|v| v.to_le_bytes()).collect();
    let h = "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }\n";
    assert_eq!(read_npy_bytes(&npy(1, h, &col)).unwrap(), want);
}

fn npy_err(b: &[u8]) -> MatrixError {
    read_npy_bytes(b).unwrap_err()
}

#[test]
fn npy_errors() {
    assert!(matches!(npy_err(b"\x93NUMPX\x01\x00"), MatrixError::BadMagic));
    assert!(matches!(npy_err(b""), MatrixError::BadMagic));
    assert!(matches!(npy_err(&npy(1, "", b"")[..6]), MatrixError::BadMagic));
    let mut b = npy(1, "{}", b"");
    b[6] = 9;
    assert!(matches!(npy_err(&b), MatrixError::UnsupportedVersion { major: 9, .. }));

    for d in ["<i2", "|u1", "<c16", "|O"] {
        let h = format!("{{'descr': '{d}', 'fortran_order': False, 'shape': (2, 3), }}");
        let e = npy_err(&npy(1, &h, &[0; 96]));
        assert!(matches!(&e, MatrixError::WrongDtype { dtype, .. } if dtype.contains(d)), "{e:?}");
        assert!(e.to_string().contains(d), "{e}");
    }
    let e = npy_err(&npy(1, "{'descr': [('a', '<f8')], 'fortran_order': False, 'shape': (2,), }", &[0; 16]));
    assert!(matches!(e, MatrixError::WrongDtype { .. }), "{e:?}");

    let e = npy_err(&npy(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (6,), }", &[0; 48]));
    assert!(matches!(&e, MatrixError::BadShape { shape, .. } if shape == "(6,)"), "{e:?}");
    assert_eq!(e.to_string(), "header: shape (6,) is not 2-D (rows, cols)");
    let e = npy_err(&npy(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3, 1), }", &[0; 48]));
    assert!(matches!(e, MatrixError::BadShape { .. }), "{e:?}");

    let e = npy_err(&npy(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", &[0; 40]));
    assert!(matches!(e, MatrixError::Truncated { expected: 48, present: 40 }), "{e:?}");
    assert!(e.to_string().contains("48") && e.to_string().contains("40"));

    let e = npy_err(&npy(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, 4294967296), }", &[0; 8]));
    assert!(matches!(e, MatrixError::TooLarge { .. }), "{e:?}");
    let e = npy_err(&npy(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (100000, 100000), }", &[0; 8]));
    assert!(matches!(e, MatrixError::Truncated { expected: 80_000_000_000, present: 8 }), "{e:?}");

    let e = npy_err(&npy(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (0, 512), }", b""));
    assert!(matches!(e, MatrixError::EmptyMatrix { rows: 0, cols: 512 }), "{e:?}");
    assert_eq!(e.to_string(), "header: empty matrix 0×512");

    for h in ["{'descr': '<f8', 'fortran_order': False}", "{'descr': '<f8' 'shape': (1, 1)}", "{'descr': '<f8', 'fortran_order': 1, 'shape': (1,1)}", "not a dict", "{'shape': (1, x)}"] {
        let e = npy_err(&npy(1, h, &[0; 8]));
        assert!(matches!(e, MatrixError::BadHeader { .. }), "{h}: {e:?}");
    }
    let mut b = npy(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (1, 1), }", &[0; 8]);
    b[8] = 0xff;
    b[9] = 0xff;
    assert!(matches!(npy_err(&b), MatrixError::BadHeader { .. }));
}

#[test]
fn npy_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("scan.npy");
    std::fs::write(&p, npy(1, "{'descr': '<i2', 'fortran_order': False, 'shape': (2, 3), }", &[0; 12])).unwrap();
    let e = crate::io::npy::read_npy(&p).unwrap_err();
    assert_eq!(e.to_string(), format!("{} header: wrong dtype '<i2', expected '<f4', '>f4', '<f8' or '>f8'", p.display()));
    let e = crate::io::npy::read_npy(&dir.path().join("nope.npy")).unwrap_err();
    assert!(matches!(e, MatrixError::Io { op: "read", .. }));
}

#[test]
fn npy_rgb() {
    let data: Vec<u8> = (0..18).collect();
    let h = "{'descr': '|u1', 'fortran_order': False, 'shape': (2, 3, 3), }";
    let (r, c, px) = read_npy_rgb_bytes(&npy(1, h, &data)).unwrap();
    assert_eq!((r, c), (2, 3));
    assert_eq!(px[0], [0, 1, 2]);
    assert_eq!(px[4], [12, 13, 14]);
    // Fortran order: (i, j, k) at i + j*2 + k*6.
    let mut f = vec![0u8; 18];
    for i in 0..2 {
        for j in 0..3 {
            for k in 0..3 {
                f[i + j * 2 + k * 6] = ((i * 3 + j) * 3 + k) as u8;
            }
        }
    }
    let h = "{'descr': '|u1', 'fortran_order': True, 'shape': (2, 3, 3), }";
    assert_eq!(read_npy_rgb_bytes(&npy(1, h, &f)).unwrap().2, px);
    let e = read_npy_rgb_bytes(&npy(1, "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3, 3), }", &[0; 144])).unwrap_err();
    assert!(matches!(e, MatrixError::WrongDtype { .. }));
    let e = read_npy_rgb_bytes(&npy(1, "{'descr': '|u1', 'fortran_order': False, 'shape': (2, 3, 4), }", &[0; 24])).unwrap_err();
    assert!(matches!(e, MatrixError::BadShape { .. }));
    let e = read_npy_rgb_bytes(&npy(1, "{'descr': '|u1', 'fortran_order': False, 'shape': (2, 3, 3), }", &[0; 17])).unwrap_err();
    assert!(matches!(e, MatrixError::Truncated { expected: 18, present: 17 }));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("rgb.npy");
    std::fs::write(&p, npy(1, "{'descr': '|u1', 'fortran_order': False, 'shape': (2, 3, 3), }", &data)).unwrap();
    assert_eq!(read_npy_rgb(&p).unwrap().2, px);
}

// ---------- text ----------

#[test]
fn text_separators_comments_and_specials() {
    let m = parse_text_matrix("# header\n\n  # indented comment\n1, 2, 3\r\n4 5 6 # trailing\n7,8\t9\nnan NaN NAN\ninf -inf +1e3\n").unwrap();
    assert_eq!((m.rows, m.cols), (5, 3));
    assert_eq!(&m.data[..9], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
    assert!(m.data[9..12].iter().all(|x| x.is_nan()));
    assert_eq!(&m.data[12..], &[f64::INFINITY, f64::NEG_INFINITY, 1000.0]);
    assert_eq!(m.get(1, 2), 6.0);
    let m = parse_text_matrix("1,2,3").unwrap();
    assert_eq!((m.rows, m.cols), (1, 3));
}

#[test]
fn text_errors() {
    let e = parse_text_matrix("# c\n1 2 3\n4 5 6\n7 8\n").unwrap_err();
    assert!(matches!(e, MatrixError::Ragged { line: 4, count: 2, expected: 3, first_line: 2 }), "{e:?}");
    assert_eq!(e.to_string(), "line 4: has 2 values, expected 3 as on line 2");
    let e = parse_text_matrix("1 2 3\n4 five 6\n").unwrap_err();
    assert!(matches!(&e, MatrixError::BadNumber { line: 2, field: 2, token } if token == "five"), "{e:?}");
    assert_eq!(e.to_string(), "line 2 field 2: \"five\" is not a number");
    let e = parse_text_matrix("1,,3\n").unwrap_err();
    assert!(matches!(e, MatrixError::EmptyField { line: 1, field: 2 }), "{e:?}");
    let e = parse_text_matrix("1,2,\n").unwrap_err();
    assert!(matches!(e, MatrixError::EmptyField { line: 1, field: 3 }), "{e:?}");
    assert!(matches!(parse_text_matrix("").unwrap_err(), MatrixError::NoData));
    assert!(matches!(parse_text_matrix("# only\n\n   \n").unwrap_err(), MatrixError::NoData));
    let e = parse_text_bytes(b"1 2\n3 \xff\n").unwrap_err();
    assert!(matches!(e, MatrixError::InvalidUtf8 { line: 2, byte: 3 }), "{e:?}");

    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("scan.txt");
    std::fs::write(&p, "1 2\n3\n").unwrap();
    let e = read_text_matrix(&p).unwrap_err();
    assert_eq!(e.to_string(), format!("{} line 2: has 1 values, expected 2 as on line 1", p.display()));
    std::fs::write(&p, "").unwrap();
    assert_eq!(read_text_matrix(&p).unwrap_err().to_string(), format!("{}: no data rows (file is empty or has only comments)", p.display()));
}

/// The tests' rule for the real scans (fixtures/real/, then ../shared/data/).
#[path = "../../../tests/common/real.rs"]
mod real;

/// The real scan as text: the probe's 1.4 MB dump, derived from the vendored fran_cut.
#[test]
fn fran_cut_parses_to_512_by_512() {
    let p = real::fran_dump();
    let t = std::time::Instant::now();
    let m = read_text_matrix(&p).unwrap();
    let took = t.elapsed();
    assert_eq!((m.rows, m.cols), (512, 512));
    let text = std::fs::read_to_string(&p).unwrap();
    let nan_tokens = text.lines().filter(|l| !l.trim_start().starts_with('#')).flat_map(|l| l.split_whitespace()).filter(|t| t.eq_ignore_ascii_case("nan")).count();
    assert!(nan_tokens > 0);
    assert_eq!(m.data.iter().filter(|x| x.is_nan()).count(), nan_tokens);
    assert!(took.as_secs_f64() < 1.0, "parsing took {took:?}");
}
