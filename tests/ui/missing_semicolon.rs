mechgen::mechanism! {
    model oscillator;
    coordinates x;
    parameter m: "kg" = 1.0;
    parameter k: "N/m" = 100;
    parameter c: "N*s/m" = 2;
    kinetic = 1/2*m*x_dot^2;
    potential = 1/2*k*x^2
    dissipation = 1/2*c*x_dot^2;
}

fn main() {}
