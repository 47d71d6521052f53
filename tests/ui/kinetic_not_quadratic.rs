mechgen::mechanism! {
    model oscillator;
    coordinates x;
    parameter m: "kg" = 1.0;
    parameter k: "N/m" = 100;
    constant c: "s/m" = 1;
    kinetic = 1/2*m*c*x_dot^3;
    potential = 1/2*k*x^2;
}

fn main() {}
