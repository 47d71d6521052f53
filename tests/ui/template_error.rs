mechgen::mechanism! {
    model bouncer;
    parameter m: "kg" = 1.0;
    geometry bounce(base = 0.1);
    template bounce(base: "m") needs m {
        coordinates x;
        kinetic = 1/2*m*x_dot^2;
        potential = 1/2*stiffness*(x - base)^2;
    }
}

fn main() {}
