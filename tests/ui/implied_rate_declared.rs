mechgen::mechanism! {
    model lever;
    coordinates x: "m";
    parameter m: "kg" = 1.0;
    let tip = 2*x;
    let tip_dot = 2*x_dot;
    kinetic = 1/2*m*tip_dot^2;
}

fn main() {}
