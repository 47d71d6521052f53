//! Certified domains at run time, as properties: random states inside a model's declared domain never
//! report `OUT_OF_DOMAIN` or `SINGULAR`, and states outside always report `OUT_OF_DOMAIN` — from `rhs`,
//! `outputs` and `dependents` alike, in `f64` and in SIMD lanes. The models: the shipped exact
//! McPherson and variant (`domain zu - zs in -0.2..0.2`) and a slider-crank through a full turn
//! (`coordinates phi in -pi..pi`).

use mechgen::models::{mcpherson_exact as exact, mcpherson_variant as variant};
use mechgen::runtime::Status;
use proptest::prelude::*;

mechgen::mechanism! {
    model crank;
    coordinates phi in -pi..pi;
    parameter r: "m" = 0.05;
    parameter Lc: "m" = 0.18;
    parameter J: "kg*m^2" = 0.004;
    parameter ms: "kg" = 0.6;
    parameter k: "N/m" = 3000;
    parameter s0: "m" = 0.17;
    parameter c: "N*s/m" = 4;
    dependent s = r + Lc;
    constraint (s - r*cos(phi))^2 + (r*sin(phi))^2 - Lc^2 = 0;
    kinetic = 1/2*J*phi_dot^2 + 1/2*ms*s_dot^2;
    potential = 1/2*k*(s - s0)^2;
    dissipation = 1/2*c*s_dot^2;
    output piston = s;
}

/// The statuses of `rhs`, `outputs` and `dependents` of the exact and variant models at a state.
fn suspension_statuses(zs: f64, zu: f64, v: [f64; 2], zr: f64, zr_dot: f64) -> Vec<Status> {
    let (q, u, ud) = ([zs, zu], [zr], [zr_dot]);
    let (pe, pv) = (exact::Params::<f64>::default(), variant::Params::<f64>::default());
    vec![
        exact::rhs(&pe, 0.0, &q, &v, &u, &ud).1,
        exact::outputs(&pe, 0.0, &q, &v, &u, &ud).1,
        exact::dependents(&pe, 0.0, &q, &v, &u, &ud).1,
        variant::rhs(&pv, 0.0, &q, &v, &u, &ud).1,
        variant::outputs(&pv, 0.0, &q, &v, &u, &ud).1,
        variant::dependents(&pv, 0.0, &q, &v, &u, &ud).1,
    ]
}

fn crank_statuses(phi: f64, phi_dot: f64) -> Vec<Status> {
    let p = crank::Params::<f64>::default();
    vec![
        crank::rhs(&p, 0.0, &[phi], &[phi_dot], &[], &[]).1,
        crank::outputs(&p, 0.0, &[phi], &[phi_dot], &[], &[]).1,
        crank::dependents(&p, 0.0, &[phi], &[phi_dot], &[], &[]).1,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn suspension_states_inside_the_travel_are_ok(
        zs in -0.3f64..0.3,
        travel in -0.2f64..=0.2,
        v in prop::array::uniform2(-3.0f64..3.0),
        zr in -0.1f64..0.1,
        zr_dot in -2.0f64..2.0,
    ) {
        // zu - zs is computed in floating point: keep it inside the closed range after rounding.
        let zu = zs + travel;
        prop_assume!((zu - zs).abs() <= 0.2);
        for s in suspension_statuses(zs, zu, v, zr, zr_dot) {
            prop_assert!(s.is_ok(), "{s:?} at zs = {zs}, zu = {zu}");
        }
    }

    #[test]
    fn suspension_states_outside_the_travel_are_out_of_domain(
        zs in -0.3f64..0.3,
        excess in 1e-9f64..0.5,
        sign in prop::bool::ANY,
        v in prop::array::uniform2(-3.0f64..3.0),
    ) {
        let travel = if sign { 0.2 + excess } else { -0.2 - excess };
        let zu = zs + travel;
        prop_assume!((zu - zs).abs() > 0.2);
        for s in suspension_statuses(zs, zu, v, 0.0, 0.0) {
            prop_assert!(s.contains(Status::OUT_OF_DOMAIN), "{s:?} at zs = {zs}, zu = {zu}");
        }
    }

    #[test]
    fn crank_states_over_the_whole_turn_are_ok(phi in -std::f64::consts::PI..=std::f64::consts::PI, phi_dot in -50.0f64..50.0) {
        for s in crank_statuses(phi, phi_dot) {
            prop_assert!(s.is_ok(), "{s:?} at phi = {phi}");
        }
    }

    #[test]
    fn crank_states_past_the_turn_are_out_of_domain(excess in 1e-12f64..10.0, sign in prop::bool::ANY, phi_dot in -50.0f64..50.0) {
        let phi = if sign { std::f64::consts::PI + excess } else { -std::f64::consts::PI - excess };
        for s in crank_statuses(phi, phi_dot) {
            prop_assert!(s.contains(Status::OUT_OF_DOMAIN), "{s:?} at phi = {phi}");
        }
    }
}

#[test]
fn a_nan_state_is_out_of_domain_and_the_lanes_report_their_own() {
    let p = exact::Params::<f64>::default();
    let (_, s) = exact::rhs(&p, 0.0, &[f64::NAN, 0.0], &[0.0; 2], &[0.0], &[0.0]);
    assert!(s.contains(Status::OUT_OF_DOMAIN), "{s:?}");
    // Four lanes, one outside: the vector reports it; the same lanes without it are OK.
    use wide::f64x4;
    let p4 = exact::Params::<f64x4>::default();
    let zu = f64x4::from([0.0, 0.1, -0.19, 0.25]);
    let zero = f64x4::splat(0.0);
    let (_, s) = exact::rhs(&p4, zero, &[zero, zu], &[zero; 2], &[zero], &[zero]);
    assert!(s.contains(Status::OUT_OF_DOMAIN), "{s:?}");
    let zu = f64x4::from([0.0, 0.1, -0.19, 0.2]);
    let (_, s) = exact::rhs(&p4, zero, &[zero, zu], &[zero; 2], &[zero], &[zero]);
    assert!(s.is_ok(), "{s:?}");
}

#[test]
fn the_driver_stops_at_the_domain_with_the_time_and_state() {
    use mechgen::runtime::{Method, SimOptions, road, simulate};
    // A 0.3 m step of the road drives the wheel far beyond the certified travel.
    let p = exact::Params::<f64>::default();
    let roads = [road::parse("step:t0=0.1,t1=0.11,h=0.3").unwrap()];
    let opts = SimOptions { t_end: 1.0, method: Method::Rk4 { dt: 1e-3 }, ..SimOptions::default() };
    let err = simulate(&p, &roads, &[0.0; 4], &opts).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("state outside the declared domain") && text.contains("t ="), "{text}");
    assert!(err.state().is_some_and(|s| s.len() == 4), "{err:?}");
}
