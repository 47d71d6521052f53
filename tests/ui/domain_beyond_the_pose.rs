mechgen::mechanism! {
    model bead;
    coordinates x in -1.2..1.2;
    parameter m: "kg" = 1.0;
    constant r: "m" = 1;
    dependent y = r;
    constraint x^2 + y^2 = r^2;
    kinetic = 1/2*m*(x_dot^2 + y_dot^2);
}

fn main() {}
