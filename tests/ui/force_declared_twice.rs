mechgen::mechanism! {
    model driven;
    coordinates x: "m";
    parameter m: "kg" = 1.0;
    parameter F0: "N" = 2;
    parameter w: "1/s" = 9;
    kinetic = 1/2*m*x_dot^2;
    force x = F0*sin(w*t);
    force x = -F0;
}

fn main() {}
