mechgen::mechanism! {
    model pendulum;
    coordinates x: "m", θ: "rad";
    parameter m: "kg" = 1.0;
    kinetic = 1/2*m*x_dot^2;
}

fn main() {}
