//! The canonical total order of expressions: it sorts the terms of sums and the factors of products.
//!
//! Sums are ordered like monomials in lexicographic order (`x + x*y + x^2 + y`); products are ordered by
//! base, then exponent. The order depends on structure and symbol names only, never on ids, so the
//! canonical text of an expression does not depend on the order in which it was built.
//!
//! Comparing two composite nodes descends into them until they differ, so comparing the members of a
//! deep chain (`sin(sin(...(x)...))` and its derivatives) costs the chain's depth each time. The
//! results of those descents are memoised per pair of ids (ids are never reused and a node never
//! changes, so a pair always compares the same way), which makes the order of a chain's members cost
//! a few steps each after the first; the memo only changes how fast the order is found, never the
//! order.

use std::cmp::Ordering;

use super::{ExprId, Node, Pool, Rational};

/// The most comparisons the order memo keeps: past it, it starts afresh (about 24 MiB at most).
const ORDER_MEMO_LIMIT: usize = 1 << 20;

/// The heights at which comparisons are memoised (every eighth).
const ORDER_MEMO_STRIDE: u32 = 8;

impl Pool {
    /// The non-numeric factors of a term: the operands of a product after its coefficient, or the term.
    fn term_factors<'a>(&'a self, e: &'a ExprId) -> &'a [ExprId] {
        match self.node(*e) {
            Node::Mul(fs) => match self.node(fs[0]) {
                Node::Num(_) => &fs[1..],
                _ => fs,
            },
            Node::Num(_) => &[],
            _ => std::slice::from_ref(e),
        }
    }

    /// A factor as `(base, exponent)`, `None` standing for exponent 1.
    fn split_pow(&self, e: ExprId) -> (ExprId, Option<&Rational>) {
        match self.node(e) {
            Node::Pow(b, x) => (*b, Some(x)),
            _ => (e, None),
        }
    }

    fn cmp_exponent(a: Option<&Rational>, b: Option<&Rational>) -> Ordering {
        match (a, b) {
            (None, None) => Ordering::Equal,
            (Some(x), Some(y)) => x.cmp(y),
            (Some(x), None) => x.cmp(&Rational::from_integer(1.into())),
            (None, Some(y)) => Rational::from_integer(1.into()).cmp(y),
        }
    }

    /// Total order of terms of a sum.
    pub fn cmp_expr(&self, a: ExprId, b: ExprId) -> Ordering {
        if a == b {
            return Ordering::Equal;
        }
        let fa = self.term_factors(&a);
        let fb = self.term_factors(&b);
        for (&x, &y) in fa.iter().zip(fb.iter()) {
            let o = self.cmp_factor(x, y);
            if o != Ordering::Equal {
                return o;
            }
        }
        fa.len().cmp(&fb.len()).then_with(|| self.cmp_base(a, b))
    }

    /// Total order of factors of a product: by base, then by exponent.
    pub fn cmp_factor(&self, a: ExprId, b: ExprId) -> Ordering {
        if a == b {
            return Ordering::Equal;
        }
        let (ba, xa) = self.split_pow(a);
        let (bb, xb) = self.split_pow(b);
        self.cmp_base(ba, bb).then_with(|| Self::cmp_exponent(xa, xb))
    }

    fn rank(&self, e: ExprId) -> u8 {
        match self.node(e) {
            Node::Num(_) => 0,
            Node::Sym(_) => 1,
            Node::Call(..) => 2,
            Node::Atan2(_) => 3,
            Node::Pow(..) => 4,
            Node::Mul(_) => 5,
            Node::Add(_) => 6,
        }
    }

    fn cmp_base(&self, a: ExprId, b: ExprId) -> Ordering {
        if a == b {
            return Ordering::Equal;
        }
        let o = self.rank(a).cmp(&self.rank(b));
        if o != Ordering::Equal {
            return o;
        }
        match (self.node(a), self.node(b)) {
            (Node::Num(x), Node::Num(y)) => x.cmp(y),
            (Node::Sym(x), Node::Sym(y)) => self.symbol(*x).name.cmp(&self.symbol(*y).name).then_with(|| x.cmp(y)),
            // `Func`'s declaration order is its names' alphabetical order (checked in the tests).
            (Node::Call(f, _), Node::Call(g, _)) if f != g => f.cmp(g),
            _ => self.cmp_composite_memo(a, b),
        }
    }

    /// [`Pool::cmp_composite`], memoised per pair (stored once, for the smaller id first) at every
    /// [`ORDER_MEMO_STRIDE`]-th height of the lower of the two: a descent that does not stop early then
    /// meets a memoised pair within that many steps, and the memo holds a fraction of the pairs.
    fn cmp_composite_memo(&self, a: ExprId, b: ExprId) -> Ordering {
        if !self.height(a).min(self.height(b)).is_multiple_of(ORDER_MEMO_STRIDE) {
            return self.cmp_composite(a, b);
        }
        let (key, flip) = if a < b { ((a, b), false) } else { ((b, a), true) };
        let known = self.order_memo.borrow().get(&key).copied();
        let o = match known {
            Some(o) => o,
            None => {
                let o = self.cmp_composite(key.0, key.1);
                let mut memo = self.order_memo.borrow_mut();
                if memo.len() >= ORDER_MEMO_LIMIT {
                    memo.clear();
                }
                memo.insert(key, o);
                o
            }
        };
        if flip { o.reverse() } else { o }
    }

    /// The order of two distinct composite nodes of one rank (two calls of one function, two `atan2`,
    /// two powers, two products or two sums): by their operands.
    fn cmp_composite(&self, a: ExprId, b: ExprId) -> Ordering {
        match (self.node(a), self.node(b)) {
            (Node::Call(_, x), Node::Call(_, y)) => self.cmp_expr(*x, *y),
            (Node::Atan2([y1, x1]), Node::Atan2([y2, x2])) => {
                self.cmp_expr(*y1, *y2).then_with(|| self.cmp_expr(*x1, *x2))
            }
            (Node::Pow(b1, e1), Node::Pow(b2, e2)) => self.cmp_base(*b1, *b2).then_with(|| e1.cmp(e2)),
            (Node::Mul(xs), Node::Mul(ys)) | (Node::Add(xs), Node::Add(ys)) => {
                for (x, y) in xs.iter().zip(ys.iter()) {
                    let o = self.cmp_expr(*x, *y);
                    if o != Ordering::Equal {
                        return o;
                    }
                }
                xs.len().cmp(&ys.len())
            }
            _ => Ordering::Equal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::Func;

    /// Calls of different functions are ordered by `Func`'s declaration order, which must be the order
    /// of their names.
    #[test]
    fn functions_are_declared_in_the_order_of_their_names() {
        let all = [Func::Cos, Func::Exp, Func::Ln, Func::Sin, Func::Tan];
        for pair in all.windows(2) {
            assert!(pair[0] < pair[1] && pair[0].name() < pair[1].name(), "{pair:?}");
        }
    }
}
