//! A template in a file of the user's crate, instantiated by the macro: `use "path";` is relative to
//! the crate's manifest directory. The solver matches the pendulum's equation written by hand.

mechgen::mechanism! {
    model pendulum;
    use "tests/data/pendulum_template.mech";
    parameter m: "kg" = 2.0;
    parameter g: "m/s^2" = 9.81;
    geometry pendulum(O = (0.1, 1.0), length = 0.8);
}

#[test]
fn the_instance_is_the_hand_written_pendulum() {
    let p = pendulum::Params::<f64>::default();
    for phi in [-3.0, -1.0, 0.0, 0.3, 2.5] {
        let (qdd, status) = pendulum::rhs(&p, 0.0, &[phi], &[0.7], &[], &[]);
        assert!(status.is_ok());
        // m L^2 phi'' = -m g L sin(phi).
        let want = -9.81 / 0.8 * f64::sin(phi);
        assert!((qdd[0] - want).abs() < 1e-12, "phi = {phi}: {} vs {want}", qdd[0]);
        let (y, _) = pendulum::outputs(&p, 0.0, &[phi], &[0.7], &[], &[]);
        assert!((y[0] - (0.1 + 0.8 * f64::sin(phi))).abs() < 1e-15);
    }
    assert_eq!(pendulum::INFO.output_units, &["m"]);
}
