mechgen::mechanism! {
    model crank;
    coordinates phi in -pi..pi;
    parameter J: "kg*m^2" = 0.01;
    parameter ms: "kg" = 0.5;
    constant r = 0.2;
    constant Lc = 0.15;
    dependent s = r + Lc;
    constraint (s - r*cos(phi))^2 + (r*sin(phi))^2 = Lc^2;
    kinetic = 1/2*J*phi_dot^2 + 1/2*ms*s_dot^2;
}

fn main() {}
