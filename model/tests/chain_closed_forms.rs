//! The generic DH chain against the thesis' closed forms (3.13)-(3.15) and (3.22)-(3.24).

use footfall_model::chain::{Chain, DhLink};
use footfall_model::models::cgw::CgwParams;
use footfall_model::GRAVITY;
use nalgebra::{DMatrix, DVector};

const STATES: [[f64; 4]; 4] = [
    [0.2, 2.9, -1.1, 0.4],
    [-0.25, -2.7, 0.7, -1.3],
    [0.0, 3.1, 0.0, 2.0],
    [1.0, 0.5, -2.0, 3.0],
];

fn close(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).amax()
}

#[test]
fn nip_matches_3_13_to_3_15() {
    let (m, l) = (1.3, 0.9);
    let ch = Chain::new(
        vec![DhLink::new(l, m, l, 0.0), DhLink::new(l, 0.0, 0.0, 0.0)],
        GRAVITY,
    )
    .unwrap();
    assert_eq!(ch.dynamic_dof(), 1, "the massless swing leg is kinematic");
    for s in STATES {
        let (th, dth) = ([s[0], s[1]], [s[2], s[3]]);
        let mm = DMatrix::from_row_slice(2, 2, &[m * l * l, 0.0, 0.0, 0.0]);
        assert!(close(&ch.mass_matrix(&th), &mm) < 1e-12);
        assert!(ch.coriolis_matrix(&th, &dth).amax() < 1e-12);
        // (3.15) prints +mgl sin θ1; with M θ̈ + g = 0 that would give θ̈ = -(g/l) sin θ1,
        // contradicting (3.20) θ̈ = (g/l) sin θ1 and the CGW's (3.24) (c4 < 0). g = ∂𝒰/∂θ is
        // -mgl sin θ1, which is what the chain computes and (3.20) needs.
        let g = DVector::from_column_slice(&[-m * GRAVITY * l * s[0].sin(), 0.0]);
        assert!((ch.gravity_vector(&th) - g).amax() < 1e-12);
    }
}

/// The constants of (3.22)-(3.24).
struct C {
    c1: f64,
    c2: f64,
    c3: f64,
    c4: f64,
    c5: f64,
}

fn constants(p: &CgwParams) -> C {
    let (m1, m2, mh, lc, lt) = (p.m_leg, p.m_leg, p.m_hip, p.l_calf, p.l_thigh);
    C {
        c1: m2 * lt * lt,
        c2: m2 * lc * lt,
        c3: m2 * lc * lc + (lc * m1 + lc * mh + lt * mh).powi(2) / (m1 + mh),
        c4: -GRAVITY * (m1 * lc + (m2 + mh) * (lc + lt)),
        c5: -GRAVITY * m2 * lt,
    }
}

#[test]
fn cgw_matches_3_22_to_3_24() {
    let p = CgwParams::THESIS;
    let k = constants(&p);
    // (3.22)'s c3 is the stance leg's mass lumped at its centre of mass: it leaves out the
    // leg's own inertia j1 = (l - lc1)² m_H + (lc1 - l_calf)² m1 that Table 3.2 lists. The
    // chain with j1 = 0 must match (3.22) exactly; with Table 3.2's j1, M11 exceeds it by j1.
    let mut dh = p.dh();
    let j1 = dh[0].inertia;
    assert!(j1 > 0.0);
    dh[0].inertia = 0.0;
    let lumped = Chain::new(dh, GRAVITY).unwrap();
    let table = Chain::new(p.dh(), GRAVITY).unwrap();
    for s in STATES {
        let (th, dth) = ([s[0], s[1]], [s[2], s[3]]);
        let (c1, c2, c3) = (k.c1, k.c2, k.c3);
        let cs = s[1].cos();
        let m = DMatrix::from_row_slice(
            2,
            2,
            &[
                2.0 * (c1 + c2) * (1.0 + cs) + c3,
                c1 + (c1 + c2) * cs,
                c1 + (c1 + c2) * cs,
                c1,
            ],
        );
        assert!(close(&lumped.mass_matrix(&th), &m) < 1e-12, "M at {s:?}");
        let mut mj = m.clone();
        mj[(0, 0)] += j1;
        assert!(
            close(&table.mass_matrix(&th), &mj) < 1e-12,
            "M with j1 at {s:?}"
        );
        // (3.23) as printed has two typos: C12 lacks its sin θ2 and C21 carries θ̇2 for θ̇1.
        // The Christoffel form of (3.22) is the standard two-link one:
        let h = (c1 + c2) * s[1].sin();
        let cm = DMatrix::from_row_slice(
            2,
            2,
            &[-h * dth[1], -h * (dth[0] + dth[1]), h * dth[0], 0.0],
        );
        assert!(
            close(&table.coriolis_matrix(&th, &dth), &cm) < 1e-12,
            "C at {s:?}"
        );
        // Independently of both: the Christoffel symbols of (3.22)'s M, differentiated here
        // by central differences, C_ij = Σ_k ½ (∂M_ij/∂θ_k + ∂M_ik/∂θ_j - ∂M_jk/∂θ_i) θ̇_k.
        // The step h = 1e-5 leaves a truncation error of order h² |M'''| ≈ 1e-10 · c.
        let m_of = |t: [f64; 2]| {
            let cs = t[1].cos();
            [
                [2.0 * (c1 + c2) * (1.0 + cs) + c3, c1 + (c1 + c2) * cs],
                [c1 + (c1 + c2) * cs, c1],
            ]
        };
        let hd = 1e-5;
        let dm = |i: usize, j: usize, k: usize| {
            let (mut up, mut down) = (th, th);
            up[k] += hd;
            down[k] -= hd;
            (m_of(up)[i][j] - m_of(down)[i][j]) / (2.0 * hd)
        };
        let christoffel = DMatrix::from_fn(2, 2, |i, j| {
            (0..2)
                .map(|k| 0.5 * (dm(i, j, k) + dm(i, k, j) - dm(j, k, i)) * dth[k])
                .sum::<f64>()
        });
        let scale = (c1 + c2) * (dth[0].abs() + dth[1].abs()).max(1.0);
        assert!(
            close(&table.coriolis_matrix(&th, &dth), &christoffel) < 1e-8 * scale,
            "C vs the Christoffel symbols of (3.22) at {s:?}:\n{christoffel}"
        );
        // and the printed (3.23)'s C11 = -(c1 + c2) sin θ2 θ̇2 and C22 = 0 are right
        let c11 = -(c1 + c2) * s[1].sin() * dth[1];
        assert!((christoffel[(0, 0)] - c11).abs() < 1e-8 * scale);
        assert!(christoffel[(1, 1)].abs() < 1e-8 * scale);
        let g = DVector::from_column_slice(&[
            k.c4 * s[0].sin() + k.c5 * (s[0] + s[1]).sin(),
            k.c5 * (s[0] + s[1]).sin(),
        ]);
        assert!((table.gravity_vector(&th) - g).amax() < 1e-12, "g at {s:?}");
    }
}

#[test]
fn christoffel_c_satisfies_the_skew_property() {
    // Ṁ - 2C is skew-symmetric for the Christoffel C: a check of C that needs no closed form,
    // here on the 5-link chain.
    let ch = Chain::new(footfall_model::models::five_link::table_7_2(0.0), GRAVITY).unwrap();
    let th = [0.1, -0.2, 0.3, 2.8, 0.4];
    let dth = [-0.7, 0.5, 1.1, -0.3, 0.9];
    let h = 1e-6;
    let plus: Vec<f64> = th.iter().zip(&dth).map(|(t, d)| t + h * d).collect();
    let minus: Vec<f64> = th.iter().zip(&dth).map(|(t, d)| t - h * d).collect();
    let mdot = (ch.mass_matrix(&plus) - ch.mass_matrix(&minus)) / (2.0 * h);
    let n = mdot - 2.0 * ch.coriolis_matrix(&th, &dth);
    assert!((&n + n.transpose()).amax() < 1e-7);
}

#[test]
fn forward_dynamics_agrees_with_joint_space_equations() {
    // M(Θ) Θ̈ + C Θ̇ + F_v Θ̇ + g = τ with the absolute-angle fast path, on the 5-link with friction.
    let ch = Chain::new(footfall_model::models::five_link::table_7_2(0.05), GRAVITY).unwrap();
    let th = [0.1, -0.2, 0.3, 2.8, 0.4];
    let dth = [-0.7, 0.5, 1.1, -0.3, 0.9];
    let tau = [0.0, 1.0, -2.0, 0.5, 0.3];
    let phi = Chain::absolute_angles(&th);
    let dphi = Chain::absolute_angles(&dth);
    let mut q = vec![0.0; 5];
    Chain::add_joint_torques(&tau, &mut q);
    let mut data = ch.create_data();
    let mut ddphi = vec![0.0; 5];
    ch.forward_dynamics(&mut data, &phi, &dphi, &q, &mut ddphi);
    let ddth = DVector::from_vec(Chain::joint_angles(&ddphi));
    let lhs = ch.mass_matrix(&th) * ddth
        + ch.coriolis_matrix(&th, &dth) * DVector::from_column_slice(&dth)
        + ch.friction_matrix() * DVector::from_column_slice(&dth)
        + ch.gravity_vector(&th);
    assert!((lhs - DVector::from_column_slice(&tau)).amax() < 1e-10);
}

#[test]
fn acceleration_jacobian_matches_finite_differences() {
    let ch = Chain::new(footfall_model::models::five_link::table_7_2(0.05), GRAVITY).unwrap();
    let phi = [0.1, -0.1, 0.2, 3.0, 3.3];
    let dphi = [-0.7, 0.5, 1.1, -0.3, 0.9];
    let q = [0.3, -0.2, 0.1, 0.0, 0.4];
    let k = 5;
    let mut data = ch.create_data();
    let mut dd = vec![0.0; k];
    ch.forward_dynamics(&mut data, &phi, &dphi, &q, &mut dd);
    let zeros = vec![0.0; k * k];
    let (mut jp, mut jv) = (vec![0.0; k * k], vec![0.0; k * k]);
    ch.acceleration_jacobian(&data, &dphi, &dd, &zeros, &zeros, &mut jp, &mut jv);
    let h = 1e-6;
    for j in 0..k {
        for (which, jac) in [(0, &jp), (1, &jv)] {
            let (mut pp, mut pm) = ((phi, dphi), (phi, dphi));
            if which == 0 {
                pp.0[j] += h;
                pm.0[j] -= h;
            } else {
                pp.1[j] += h;
                pm.1[j] -= h;
            }
            let (mut a, mut b) = (vec![0.0; k], vec![0.0; k]);
            ch.forward_dynamics(&mut data, &pp.0, &pp.1, &q, &mut a);
            ch.forward_dynamics(&mut data, &pm.0, &pm.1, &q, &mut b);
            for i in 0..k {
                let fd = (a[i] - b[i]) / (2.0 * h);
                assert!(
                    (fd - jac[i * k + j]).abs() < 1e-6 * fd.abs().max(1.0),
                    "({i},{j}) {which}"
                );
            }
        }
    }
}

#[test]
fn bad_dh_data_is_rejected_with_the_link_named() {
    let mut dh = CgwParams::THESIS.dh();
    dh[1].alpha = 0.1;
    let e = Chain::new(dh, GRAVITY).unwrap_err().to_string();
    assert!(e.contains("link 2") && e.contains("planar"), "{e}");
    let mut dh = CgwParams::THESIS.dh();
    dh[0].mass = f64::NAN;
    let e = Chain::new(dh, GRAVITY).unwrap_err().to_string();
    assert!(e.contains("link 1") && e.contains("finite"), "{e}");
    let mut dh = CgwParams::THESIS.dh();
    dh[1].lc = 2.0;
    assert!(Chain::new(dh, GRAVITY).is_err());
    assert!(Chain::new(vec![], GRAVITY).is_err());
}

/// φ̈ with every sin(φ_b - φ_c), cos(φ_b - φ_c) taken directly (the forward dynamics before the
/// difference formulas), solved by LU.
fn ddphi_direct(ch: &Chain, phi: &[f64], dphi: &[f64], q: &[f64]) -> Vec<f64> {
    let th = Chain::joint_angles(phi);
    let dth = Chain::joint_angles(dphi);
    // joint space: M Θ̈ = τ - C Θ̇ - F_v Θ̇ - g, with τ = Tᵀ Q (Q = T⁻ᵀ τ)
    let k = phi.len();
    let tau = DVector::from_fn(k, |i, _| (i..k).map(|j| q[j]).sum::<f64>());
    let rhs = tau
        - ch.coriolis_matrix(&th, &dth) * DVector::from_column_slice(&dth)
        - ch.friction_matrix() * DVector::from_column_slice(&dth)
        - ch.gravity_vector(&th);
    let ddth = ch.mass_matrix(&th).lu().solve(&rhs).unwrap();
    Chain::absolute_angles(ddth.as_slice())
}

#[test]
fn forward_dynamics_by_the_difference_formulas_matches_direct_sines_to_1e_12() {
    // the 5-link's pair sines and cosines come from the links' own by the difference formulas;
    // against the direct sines of the joint-space equations at 200 states, within 1e-12
    // (relative to max(1, |φ̈|))
    let ch = Chain::new(footfall_model::models::five_link::table_7_2(0.05), GRAVITY).unwrap();
    let mut data = ch.create_data();
    let mut x = 12345u64;
    let mut next = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let phi: Vec<f64> = (0..5).map(|_| 8.0 * next()).collect();
        let dphi: Vec<f64> = (0..5).map(|_| 6.0 * next()).collect();
        let q: Vec<f64> = (0..5).map(|_| 4.0 * next()).collect();
        let mut dd = vec![0.0; 5];
        ch.forward_dynamics(&mut data, &phi, &dphi, &q, &mut dd);
        let want = ddphi_direct(&ch, &phi, &dphi, &q);
        for (a, b) in dd.iter().zip(&want) {
            worst = worst.max((a - b).abs() / b.abs().max(1.0));
        }
    }
    eprintln!("worst relative difference {worst:e}");
    assert!(worst < 1e-12, "worst relative difference {worst:e}");
}

#[test]
fn joint_torques_of_inverts_add_joint_torques() {
    let tau = [0.0, 1.0, -2.0, 0.5, 0.3];
    let mut q = vec![0.0; 5];
    Chain::add_joint_torques(&tau, &mut q);
    let mut back = [f64::NAN; 5];
    Chain::joint_torques_of(&q, &mut back);
    for (b, t) in back.iter().zip(tau) {
        assert!((b - t).abs() < 1e-15, "{back:?} vs {tau:?}");
    }
}
