mechgen::mechanism! {
    model oscillator;
    coordinates x: "m";
    parameter m: "kg" = 1.0;
    parameter k: "N/m" = 100;
    kinetic = 1/2*m*x_dot^2;
    potential = 1/2*k*x^2
}

fn main() {}
