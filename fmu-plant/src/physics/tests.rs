//! Physics against closed forms.

use super::*;

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn ocv_matches_the_corrected_curve_and_the_printed_sign_does_not() {
    let ocv = OcvCurve::default();
    assert!((ocv.v_oc(0.05) - 3.21).abs() < 0.005, "{}", ocv.v_oc(0.05));
    assert!((ocv.v_oc(0.50) - 3.69).abs() < 0.005, "{}", ocv.v_oc(0.50));
    assert!((ocv.v_oc(0.99) - 4.19).abs() < 0.005, "{}", ocv.v_oc(0.99));
    // The formula as printed (+K3 ln z) gives 2.82 V at 50 %: not a Li-ion cell.
    let z: f64 = 0.5;
    let printed = ocv.k0 - ocv.k1 / z - ocv.k2 * z + ocv.k3 * z.ln() + ocv.k4 * (1.0 - z).ln();
    assert!((printed - 2.82).abs() < 0.005, "{printed}");
}

#[test]
fn ocv_derivative_and_integral_are_consistent() {
    let ocv = OcvCurve::default();
    for &z in &[0.1, 0.3, 0.5, 0.7, 0.9] {
        let d = 1e-6;
        let num = (ocv.v_oc(z + d) - ocv.v_oc(z - d)) / (2.0 * d);
        assert!(close(ocv.dv_dz(z), num, 1e-6), "dv/dz at {z}");
        // Midpoint rule over a tiny drop and Simpson's rule over a large one.
        assert!(close(
            ocv.integral_over_drop(z, 1e-9) / 1e-9,
            ocv.v_oc(z - 0.5e-9),
            1e-12
        ));
        let (a, b) = (z - 0.05, z);
        let n = 200;
        let hh = (b - a) / n as f64;
        let mut s = ocv.v_oc(a) + ocv.v_oc(b);
        for j in 1..n {
            s += if j % 2 == 1 { 4.0 } else { 2.0 } * ocv.v_oc(a + j as f64 * hh);
        }
        assert!(
            close(ocv.integral_over_drop(z, 0.05), s * hh / 3.0, 1e-10),
            "integral at {z}"
        );
    }
}

fn cell() -> EcmParams {
    PlantParams::default().cell
}

#[test]
fn rc_step_response_is_the_exponential() {
    let (p, ocv) = (cell(), OcvCurve::default());
    let s0 = EcmState { soc: 0.6, v_c: 0.0 };
    let i = 2.0;
    for &t in &[1.0, 5.0, 17.0, 60.0] {
        let (s, _) = p.step(&ocv, &s0, i, t).unwrap();
        let expected = p.r_t * i * (1.0 - (-t / p.tau).exp());
        assert!(
            close(s.v_c, expected, 1e-14),
            "v_C({t}) = {} vs {expected}",
            s.v_c
        );
    }
}

#[test]
fn soc_is_coulomb_counting() {
    let (p, ocv) = (cell(), OcvCurve::default());
    let s0 = EcmState { soc: 0.9, v_c: 0.0 };
    let (s, _) = p.step(&ocv, &s0, 1.22, 3600.0).unwrap();
    // 1.22 A for one hour = 0.5 of 2.44 Ah, times η.
    assert!(close(s.soc, 0.9 - 0.98 * 0.5, 1e-14), "{}", s.soc);
}

#[test]
fn sc_discharges_linearly_at_constant_current() {
    let sc = PlantParams::default().sc;
    let (v, e) = sc.step(600.0, 63.0, 10.0).unwrap();
    assert!(close(v, 590.0, 1e-15), "{v}");
    assert!(close(
        e.internal,
        0.5 * 63.0 * (600.0f64.powi(2) - 590.0f64.powi(2)),
        1e-13
    ));
    assert!(close(e.loss, 0.043 * 63.0 * 63.0 * 10.0, 1e-14));
    assert!(
        sc.step(1.0, 100.0, 10.0).is_err(),
        "an SC step below 0 V must be refused"
    );
}

fn run(plant: &mut Plant, i_b: f64, i_sc: f64, h: f64, n: usize) {
    for _ in 0..n {
        plant.step(i_b, i_sc, h / n as f64).unwrap();
    }
}

#[test]
fn one_step_of_h_equals_n_steps_of_h_over_n() {
    let params = PlantParams {
        v_cell_noise_std: 0.0,
        ..PlantParams::default()
    };
    for &(i_b, i_sc, h) in &[
        (120.0, -80.0, 1.0),
        (-150.0, 200.0, 7.3),
        (35.0, 0.0, 100.0),
    ] {
        let mut one = Plant::new(params, 0.0).unwrap();
        run(&mut one, i_b, i_sc, h, 1);
        for n in [2, 10, 1000] {
            let mut many = Plant::new(params, 0.0).unwrap();
            run(&mut many, i_b, i_sc, h, n);
            let (a, b) = (one.outputs(i_b, i_sc), many.outputs(i_b, i_sc));
            let pairs = [
                ("soc_b", a.soc_b, b.soc_b),
                ("soc_cell", a.soc_cell, b.soc_cell),
                ("v_c_cell", a.v_c_cell, b.v_c_cell),
                ("v_b", a.v_b, b.v_b),
                ("v_sc", a.v_sc, b.v_sc),
                ("e_b", a.e_b_internal_kj, b.e_b_internal_kj),
                ("e_sc", a.e_sc_internal_kj, b.e_sc_internal_kj),
                ("e_loss", a.e_loss_kj, b.e_loss_kj),
                ("e_delivered", a.e_delivered_kj, b.e_delivered_kj),
            ];
            for (name, x, y) in pairs {
                assert!(
                    close(x, y, 1e-12),
                    "{name}: 1 step {x} vs {n} steps {y} (i_b {i_b}, h {h})"
                );
            }
        }
    }
}

#[test]
fn energy_balance_internal_equals_delivered_plus_losses() {
    // Meters of 1 s steps against Simpson's rule on the terminal and internal powers read from a
    // second plant stepped finely under the same held currents: the balance is checked against
    // powers, not against the meters' own formulas.
    let params = PlantParams::default();
    let mut plant = Plant::new(params, 0.0).unwrap();
    let mut fine = Plant::new(params, 0.0).unwrap();
    let (mut delivered, mut internal) = (0.0, 0.0);
    let sub = 64;
    for k in 0..300 {
        let i_b = 80.0 * (0.05 * k as f64).sin() + 20.0;
        let i_sc = 150.0 * (0.13 * k as f64).cos();
        plant.step(i_b, i_sc, 1.0).unwrap();
        let mut pd = Vec::with_capacity(sub + 1);
        let mut pi = Vec::with_capacity(sub + 1);
        for j in 0..=sub {
            let o = fine.outputs(i_b, i_sc);
            pd.push(o.v_b * i_b + o.v_t * i_sc);
            pi.push(o.v_oc_b * i_b + o.v_sc * i_sc);
            if j < sub {
                fine.step(i_b, i_sc, 1.0 / sub as f64).unwrap();
            }
        }
        let simpson = |p: &[f64]| {
            let mut s = p[0] + p[sub];
            for (j, v) in p.iter().enumerate().take(sub).skip(1) {
                s += if j % 2 == 1 { 4.0 } else { 2.0 } * v;
            }
            s / (3.0 * sub as f64)
        };
        delivered += simpson(&pd);
        internal += simpson(&pi);
    }
    let m = *plant.meters();
    assert!(
        close(m.delivered, delivered, 1e-9),
        "delivered {} vs {delivered}",
        m.delivered
    );
    assert!(close(m.battery_internal + m.sc_internal, internal, 1e-9));
    let balance = m.battery_internal + m.sc_internal - (m.delivered + m.loss);
    assert!(
        balance.abs() <= 1e-12 * (m.battery_internal.abs() + m.sc_internal.abs()),
        "{balance}"
    );
    // SC internal energy is ½ C (v0² − v1²) in closed form.
    let sc = params.sc;
    let v0 = params.soc_sc_start * sc.v_max;
    let exact = 0.5 * sc.c * (v0 * v0 - plant.outputs(0.0, 0.0).v_sc.powi(2));
    assert!(
        close(m.sc_internal, exact, 1e-9),
        "{} vs {exact}",
        m.sc_internal
    );
}

#[test]
fn battery_internal_energy_matches_a_fine_quadrature() {
    let params = PlantParams::default();
    let mut plant = Plant::new(params, 0.0).unwrap();
    let (i_b, h) = (150.0, 600.0);
    plant.step(i_b, 0.0, h).unwrap();
    // Simpson's rule on v_OC(z(t)) i over the step.
    let k = params.pack.eta / (3600.0 * params.pack.q_ah);
    let n = 2000;
    let f = |t: f64| params.pack.n_series * params.ocv.v_oc(params.soc_b_start - k * i_b * t) * i_b;
    let dt = h / n as f64;
    let mut sum = f(0.0) + f(h);
    for j in 1..n {
        sum += if j % 2 == 1 { 4.0 } else { 2.0 } * f(j as f64 * dt);
    }
    let simpson = sum * dt / 3.0;
    assert!(close(plant.meters().battery_internal, simpson, 1e-10));
}

#[test]
fn a_step_past_a_soc_bound_is_refused_and_changes_nothing() {
    let mut plant = Plant::new(
        PlantParams {
            soc_cell_start: 0.02,
            ..PlantParams::default()
        },
        0.0,
    )
    .unwrap();
    let before = plant.clone();
    let err = plant.step(200.0, 0.0, 3600.0).unwrap_err();
    assert!(
        matches!(
            err,
            PhysicsError::SocOutOfRange {
                which: "soc_cell",
                ..
            }
        ),
        "{err}"
    );
    assert_eq!(plant, before);
    let err = plant.step(0.0, 240.0, 3600.0).unwrap_err();
    assert!(matches!(err, PhysicsError::ScSocOutOfRange { .. }), "{err}");
    assert!(plant.step(f64::NAN, 0.0, 1.0).is_err());
    assert!(plant.step(0.0, 0.0, -1.0).is_err());
    assert!(plant.step(0.0, 0.0, f64::INFINITY).is_err());
    assert_eq!(plant, before);
}

#[test]
fn invalid_parameters_are_named() {
    let bad = PlantParams {
        soc_b_start: 1.2,
        ..PlantParams::default()
    };
    let err = Plant::new(bad, 0.0).unwrap_err();
    assert!(err.to_string().contains("soc_b_start"), "{err}");
    let mut bad = PlantParams::default();
    bad.cell.q_ah = f64::NAN;
    assert!(
        Plant::new(bad, 0.0)
            .unwrap_err()
            .to_string()
            .contains("q_cell")
    );
}

#[test]
fn noise_is_seeded_gaussian_and_drawn_once_per_step() {
    let mut a = Plant::new(PlantParams::default(), 0.0).unwrap();
    let mut b = Plant::new(PlantParams::default(), 0.0).unwrap();
    let (mut sum, mut sum2, n) = (0.0, 0.0, 20_000);
    for _ in 0..n {
        a.step(10.0, 0.0, 0.1).unwrap();
        b.step(10.0, 0.0, 0.1).unwrap();
        let (oa, ob) = (a.outputs(10.0, 0.0), b.outputs(10.0, 0.0));
        assert_eq!(oa.v_cell.to_bits(), ob.v_cell.to_bits());
        // Reading twice gives the same sample.
        assert_eq!(oa.v_cell.to_bits(), a.outputs(10.0, 0.0).v_cell.to_bits());
        let e = (oa.v_cell - oa.v_cell_true) / PlantParams::default().v_cell_noise_std;
        sum += e;
        sum2 += e * e;
    }
    let mean = sum / n as f64;
    let var = sum2 / n as f64 - mean * mean;
    assert!(
        mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
        "mean {mean} var {var}"
    );
    let c = Plant::new(
        PlantParams {
            seed: 2,
            ..PlantParams::default()
        },
        0.0,
    )
    .unwrap();
    assert_ne!(
        c.noise.to_bits(),
        Plant::new(PlantParams::default(), 0.0)
            .unwrap()
            .noise
            .to_bits()
    );
}

#[test]
fn drift_grows_resistance_and_fades_capacity() {
    let params = PlantParams {
        resistance_growth_per_hour: 0.1,
        capacity_fade_per_hour: 0.05,
        ..PlantParams::default()
    };
    let mut plant = Plant::new(params, 0.0).unwrap();
    run(&mut plant, 0.0, 0.0, 3600.0, 10);
    let o = plant.outputs(0.0, 0.0);
    assert!(close(o.r_s_cell, 0.1 * 1.1, 1e-12), "{}", o.r_s_cell);
    assert!(close(o.q_cell_ah, 2.44 * 0.95, 1e-12), "{}", o.q_cell_ah);
}
