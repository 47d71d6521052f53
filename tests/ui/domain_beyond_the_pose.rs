mechgen::mechanism! {
    model bead;
    coordinates x in -1.2..1.2;
    parameter m: "kg" = 1.0;
    dependent y = 1;
    constraint x^2 + y^2 = 1;
    kinetic = 1/2*m*(x_dot^2 + y_dot^2);
}

fn main() {}
