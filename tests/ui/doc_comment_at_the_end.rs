mechgen::mechanism! {
    model oscillator;
    coordinates x: "m";
    parameter m: "kg" = 1.0;
    kinetic = 1/2*m*x_dot^2;
    /// The spring, to be added.
}

fn main() {}
