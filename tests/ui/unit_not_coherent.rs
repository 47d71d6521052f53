mechgen::mechanism! {
    model pendulum;
    coordinates phi;
    parameter m: "kg" = 1.0;
    parameter L: "mm" = 300;
    parameter g: "m/s^2" = 9.81;
    kinetic = 1/2*m*L^2*phi_dot^2;
    potential = -m*g*L*cos(phi);
}

fn main() {}
