mechgen::mechanism! {
    model lever;
    coordinates x: "m";
    parameter m: "kg" = 1.0;
    parameter k: "N/m" = 100;
    dependent y: "m";
    constraint y = 2*x + m;
    kinetic = 1/2*m*(x_dot^2 + y_dot^2);
    potential = 1/2*k*y^2;
}

fn main() {}
