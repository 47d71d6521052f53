mechgen::mechanism! {
    model oscillator;
    coordinates x;
    parameter m: "kg" = 1.0;
    parameter k: "N/m" = 100;
    potential = 1/2*k*x^2;
}

fn main() {}
