//! Hardpoint-level declarations: `geometry mcpherson(Q = (y, z), P = (y, z), C = (y, z), T = (y, z),
//! M = (y, z));` expands to the coordinates, the exact constraints, the strut, tyre and energies of a
//! planar McPherson quarter car (docs/mcpherson.md, exact kinematics), so a new geometry is a few lines of input.
//!
//! Q (arm pivot) and M (strut top mount) move with the chassis; P (ball joint), C (wheel centre) and T
//! (strut lower point) are on the wheel assembly. The declaration must give the parameters ms, mu, ks,
//! bs, kt, ktl, bt, R and IC.

use std::str::FromStr;

use proc_macro2::{Span, TokenStream};

/// The hardpoints a McPherson geometry needs, in order.
pub const MCPHERSON_POINTS: [&str; 5] = ["Q", "P", "C", "T", "M"];
/// The parameters a McPherson geometry uses.
pub const MCPHERSON_PARAMS: [&str; 9] = ["ms", "mu", "ks", "bs", "kt", "ktl", "bt", "R", "IC"];

const MCPHERSON: &str = r#"
coordinates zs, zu;
inputs zr;
domain zu - zs in -0.2..0.2;
constant YQ0 = {YQ};
constant ZQ0 = {ZQ};
constant YC0 = {YC};
constant ZC0 = {ZC};
constant YP0 = {YP};
constant ZP0 = {ZP};
constant YT0 = {YT};
constant ZT0 = {ZT};
constant YM0 = {YM};
constant ZM0 = {ZM};
constant PY = YP0 - YC0;
constant PZ = ZP0 - ZC0;
constant TY = YT0 - YC0;
constant TZ = ZT0 - ZC0;
constant L1sq = (YP0 - YQ0)^2 + (ZP0 - ZQ0)^2;
constant LTM = sqrt((YM0 - YT0)^2 + (ZM0 - ZT0)^2);
constant U0Y = (YM0 - YT0)/LTM;
constant U0Z = (ZM0 - ZT0)/LTM;
dependent YC = YC0, beta = 0;
let ZC = ZC0 + zu;
let YP = YC + cos(beta)*PY + sin(beta)*PZ;
let ZP = ZC - sin(beta)*PY + cos(beta)*PZ;
let YT = YC + cos(beta)*TY + sin(beta)*TZ;
let ZT = ZC - sin(beta)*TY + cos(beta)*TZ;
let UY = cos(beta)*U0Y + sin(beta)*U0Z;
let UZ = -sin(beta)*U0Y + cos(beta)*U0Z;
let ZQ = ZQ0 + zs;
let ZM = ZM0 + zs;
constraint (YP - YQ0)^2 + (ZP - ZQ)^2 = L1sq;
constraint UY*(ZM - ZT) - UZ*(YM0 - YT) = 0;
let l = sqrt((YM0 - YT)^2 + (ZM - ZT)^2) - LTM;
let theta = atan2(ZP0 - ZQ0, YP0 - YQ0) - atan2(ZP - ZQ, YP - YQ0);
let Zt = zu - zr;
let Ytl = YC - R*sin(beta) - YC0;
let NY = -UZ;
let NZ = UY;
let det_ic = -(YP - YQ0)*NZ + NY*(ZP - ZQ);
let a_ic = (-(YM0 - YQ0)*NZ + NY*(ZM - ZQ))/det_ic;
kinetic = 1/2*ms*zs_dot^2 + 1/2*mu*(YC_dot^2 + zu_dot^2) + 1/2*IC*beta_dot^2;
potential = 1/2*ks*l^2 + 1/2*kt*Zt^2 + 1/2*ktl*Ytl^2;
dissipation = 1/2*bs*l_dot^2 + 1/2*bt*Zt_dot^2;
output yc: "m" = YC;
output beta: "rad" = beta;
output theta: "rad" = theta;
output l: "m" = l;
output ytl: "m" = Ytl;
output yc_shift: "m" = YC - YC0;
output strut_length: "m" = l + LTM;
output motion_ratio: "1" = d(l, zu);
output wheel_rate: "N/m" = d(ks*l*d(l, zu), zu);
output ic_y: "m" = YQ0 + a_ic*(YP - YQ0);
output ic_z: "m" = ZQ + a_ic*(ZP - ZQ);
"#;

/// The declaration items of a McPherson geometry with the given hardpoints (`points[i]` is the text of
/// the `y` and `z` of `MCPHERSON_POINTS[i]`), as tokens that carry the span of the `geometry`
/// statement, so errors in them point at it.
pub fn mcpherson(points: &[(String, String); 5], span: Span) -> syn::Result<TokenStream> {
    let mut text = MCPHERSON.to_string();
    for (name, (y, z)) in MCPHERSON_POINTS.iter().zip(points) {
        text = text
            .replace(&format!("{{Y{name}}}"), &format!("({y})"))
            .replace(&format!("{{Z{name}}}"), &format!("({z})"));
    }
    let tokens = TokenStream::from_str(&text).map_err(|e| syn::Error::new(span, format!("geometry: {e}")))?;
    Ok(respan(tokens, span))
}

fn respan(tokens: TokenStream, span: Span) -> TokenStream {
    tokens
        .into_iter()
        .map(|mut tt| {
            if let proc_macro2::TokenTree::Group(g) = &tt {
                let mut ng = proc_macro2::Group::new(g.delimiter(), respan(g.stream(), span));
                ng.set_span(span);
                tt = proc_macro2::TokenTree::Group(ng);
            } else {
                tt.set_span(span);
            }
            tt
        })
        .collect()
}
