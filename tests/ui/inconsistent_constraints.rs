mechgen::mechanism! {
    model oscillator;
    coordinates x;
    parameter m: "kg" = 1.0;
    parameter k: "N/m" = 100;
    constant d: "m" = 1;
    dependent y1, y2;
    constraint y1 + y2 = x;
    constraint y1 + y2 = x + d;
    kinetic = 1/2*m*(x_dot^2 + y1_dot^2);
}

fn main() {}
