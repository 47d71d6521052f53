mechgen::mechanism! {
    model breathing_circle;
    coordinates x: "m" in -0.5..0.5;
    parameter m: "kg" = 1.0;
    parameter w: "1/s" = 1;
    constant r: "m" = 1;
    dependent y: "m" = r;
    constraint x^2 + y^2 = r^2*(1 + sin(w*t)/10);
    kinetic = 1/2*m*(x_dot^2 + y_dot^2);
}

fn main() {}
