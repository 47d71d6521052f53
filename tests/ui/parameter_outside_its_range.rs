mechgen::mechanism! {
    model oscillator;
    coordinates x;
    parameter m: "kg" = 1.0;
    parameter zeta = 1.5 in [0, 1];
    parameter k: "N/m" = 100;
    kinetic = 1/2*m*x_dot^2;
    potential = 1/2*k*x^2;
    dissipation = zeta*sqrt(k*m)*x_dot^2;
}

fn main() {}
