mechgen::mechanism! {
    model oscillator;
    coordinates x;
    inputs base;
    parameter m: "kg" = 1.0;
    parameter k: "N/m" = 100;
    let stretch = x - base;
    kinetic = 1/2*m*x_dot^2;
    potential = 1/2*k*strech^2;
}

fn main() {}
