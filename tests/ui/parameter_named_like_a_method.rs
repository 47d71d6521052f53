mechgen::mechanism! {
    model oscillator;
    coordinates x: "m";
    parameter m: "kg" = 1.0;
    parameter values: "N/m" = 100;
    kinetic = 1/2*m*x_dot^2;
    potential = 1/2*values*x^2;
}

fn main() {}
