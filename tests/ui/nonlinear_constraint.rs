mechgen::mechanism! {
    model oscillator;
    coordinates x;
    parameter m: "kg" = 1.0;
    parameter k: "N/m" = 100;
    constant a: "m" = 1;
    dependent y;
    constraint y*y = a*x;
    kinetic = 1/2*m*(x_dot^2 + y_dot^2);
}

fn main() {}
