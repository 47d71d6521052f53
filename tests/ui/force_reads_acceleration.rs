mechgen::mechanism! {
    model oscillator;
    coordinates x: "m";
    parameter m: "kg" = 1.0;
    parameter added: "kg" = 0.2;
    kinetic = 1/2*m*x_dot^2;
    force x = -added*x_ddot;
}

fn main() {}
