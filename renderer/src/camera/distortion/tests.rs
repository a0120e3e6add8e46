//! The models' forward formulas against values worked out by hand from the published formulas,
//! their Jacobians against finite differences, and the Newton inverse.

use super::*;

fn brown() -> Brown {
    Brown {
        k1: 0.1,
        k2: 0.01,
        k3: 0.001,
        p1: 0.001,
        p2: 0.002,
    }
}

fn opencv() -> OpenCv {
    OpenCv {
        k1: 0.1,
        k2: 0.01,
        k3: 0.001,
        k4: 0.05,
        k5: 0.005,
        k6: 0.0005,
        p1: 0.001,
        p2: 0.002,
        s1: 0.003,
        s2: 0.0003,
        s3: -0.002,
        s4: 0.0002,
    }
}

fn owen() -> Owen {
    Owen {
        e1: 1e-3,
        e2: 5e-2,
        e3: 1e-4,
        e4: 1e-2,
        e5: 2e-4,
        e6: -3e-4,
    }
}

fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol
}

#[test]
fn brown_matches_a_hand_computed_point() {
    // (0.1, −0.2): r² = 0.05, R = 1 + 0.005 + 0.01·0.0025 + 0.001·0.000125 = 1.005025125;
    // x_d = 0.1005025125 − 0.00004 + 0.002·0.07 = 0.1006025125,
    // y_d = −0.201005025 + 0.001·0.13 − 0.00008 = −0.200955025.
    let got = brown().distort([0.1, -0.2]);
    assert!(close(got, [0.1006025125, -0.200955025], 1e-15), "{got:?}");
    // Radial only: a point on the axis moves along it by k1 r³ + k2 r⁵ + k3 r⁷.
    let radial = Brown {
        p1: 0.0,
        p2: 0.0,
        ..brown()
    };
    let got = radial.distort([0.5, 0.0]);
    let expected = 0.5 * (1.0 + 0.1 * 0.25 + 0.01 * 0.0625 + 0.001 * 0.015625);
    assert!(close(got, [expected, 0.0], 1e-15), "{got:?}");
}

#[test]
fn opencv_matches_exact_rational_arithmetic() {
    // Evaluated in exact rational arithmetic from OpenCV's formula, then rounded.
    let got = opencv().distort([0.1, -0.2]);
    assert!(
        close(got, [0.10050137653516623, -0.20055075307033246], 1e-15),
        "{got:?}"
    );
}

#[test]
fn opencv_with_only_brown_terms_is_brown() {
    let b = brown();
    let o = OpenCv {
        k1: b.k1,
        k2: b.k2,
        k3: b.k3,
        k4: 0.0,
        k5: 0.0,
        k6: 0.0,
        p1: b.p1,
        p2: b.p2,
        s1: 0.0,
        s2: 0.0,
        s3: 0.0,
        s4: 0.0,
    };
    for p in [[0.1, -0.2], [-0.33, 0.05], [0.0, 0.4]] {
        assert!(close(o.distort(p), b.distort(p), 1e-16));
    }
}

#[test]
fn owen_matches_a_hand_computed_point() {
    // (0.3, 0.4), r = 0.5: A = 0.05·0.25 + 0.01·0.0625 + 2e-4·0.4 − 3e-4·0.3 = 0.013115,
    // B = 1e-3·0.5 + 1e-4·0.125 = 0.0005125;
    // x_d = 0.3 + 0.0039345 − 0.000205 = 0.3037295, y_d = 0.4 + 0.005246 + 0.00015375.
    let got = owen().distort([0.3, 0.4]);
    assert!(close(got, [0.3037295, 0.40539975], 1e-15), "{got:?}");
    // The pinwheel term alone turns a point about the axis: x_d = x − e1 r y, y_d = y + e1 r x.
    let pinwheel = Owen {
        e1: 0.01,
        e2: 0.0,
        e3: 0.0,
        e4: 0.0,
        e5: 0.0,
        e6: 0.0,
    };
    let got = pinwheel.distort([0.3, 0.4]);
    assert!(close(got, [0.3 - 0.005 * 0.4, 0.4 + 0.005 * 0.3], 1e-16));
}

fn models() -> [Distortion; 3] {
    [
        Distortion::Brown(brown()),
        Distortion::OpenCv(opencv()),
        Distortion::Owen(owen()),
    ]
}

#[test]
fn jacobians_match_finite_differences() {
    let h = 1e-6;
    for m in models() {
        for p in [[0.1, -0.2], [-0.31, 0.27], [0.02, 0.0], [0.0, -0.45]] {
            let j = m.jacobian(p);
            for (col, e) in [[h, 0.0], [0.0, h]].into_iter().enumerate() {
                let plus = m.distort([p[0] + e[0], p[1] + e[1]]);
                let minus = m.distort([p[0] - e[0], p[1] - e[1]]);
                for row in 0..2 {
                    let fd = (plus[row] - minus[row]) / (2.0 * h);
                    assert!(
                        (fd - j[row][col]).abs() < 1e-8,
                        "{} at {p:?}: J[{row}][{col}] {} vs {fd}",
                        m.name(),
                        j[row][col]
                    );
                }
            }
        }
    }
}

#[test]
fn undistort_inverts_distort() {
    for m in models() {
        for p in [[0.0, 0.0], [0.1, -0.2], [-0.31, 0.27], [0.4, 0.4]] {
            let d = m.distort(p);
            let back = m.undistort(d).expect("converges");
            assert!(close(back, p, 1e-13), "{}: {p:?} → {back:?}", m.name());
        }
    }
}

#[test]
fn a_folding_distortion_is_not_invertible_over_a_wide_frame() {
    // k1 = −1: x(1 − r²) turns back at r = 1/√3; a 90° frame reaches r = 1 at its edges.
    let lens = Lens {
        fx: 100.0,
        fy: 100.0,
        skew: 0.0,
        principal_point: [100.0, 100.0],
        distortion: Distortion::Brown(Brown {
            k1: -1.0,
            k2: 0.0,
            k3: 0.0,
            p1: 0.0,
            p2: 0.0,
        }),
    };
    let err = lens.check_invertible(200, 200).unwrap_err();
    assert!(err.problem.contains("does not converge") || err.problem.contains("folds"));
    // The same lens over a narrow frame is fine.
    let narrow = Lens {
        fx: 1000.0,
        fy: 1000.0,
        ..lens
    };
    narrow.check_invertible(200, 200).unwrap();
}

#[test]
fn the_intrinsic_matrix_round_trips() {
    let lens = Lens {
        fx: 1200.0,
        fy: 1150.0,
        skew: 3.5,
        principal_point: [511.2, 380.7],
        distortion: Distortion::Owen(owen()),
    };
    let px = [100.25, 700.5];
    let back = lens.distorted_to_pixel(lens.pixel_to_distorted(px));
    assert!(close(back, px, 1e-12));
    let p = lens.undistort_pixel(px).unwrap();
    assert!(close(lens.project_normalised(p), px, 1e-9));
}
