mechgen::mechanism! {
    //! An oscillator.
    model oscillator;
    coordinates x: "m";
    parameter m: "kg" = 1.0;
    kinetic = 1/2*m*x_dot^2;
}

fn main() {}
