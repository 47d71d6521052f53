//! The expression pool: typed ids into one flat, hash-consed store of canonical nodes.
//!
//! Every node's children have smaller ids than the node itself (children-first order), so a forward
//! pass over ids visits operands before their users. Construction canonicalises: n-ary sums and products
//! are flattened and sorted, like terms and like factors are merged with exact rational coefficients,
//! and `x + 0`, `x * 1`, `x ^ 1` never survive. Two structurally equal expressions therefore have the
//! same id, which makes equality a comparison of `u32`s and CSE free.

mod canon;
mod display;
mod error;
pub mod eval;
mod node;
mod order;
mod parse;
pub mod tape;

use std::cell::RefCell;

use num_traits::{One, Zero};

use crate::hash::FxHashMap as HashMap;

pub use display::DisplayExpr;
pub use error::AlgebraError;
pub use node::{
    ExprId, Func, Node, Rational, RebuildFn, Symbol, SymbolId, SymbolKind, display_rational, int, ratio, short_rational,
};
pub use parse::{MAX_DEPTH, ParseError, ParseErrorKind};

/// The store of all expressions and symbols of one derivation.
#[derive(Clone, Debug)]
pub struct Pool {
    pub(crate) nodes: Vec<Node>,
    /// The height of each node (0 for a leaf, else one more than its highest child).
    heights: Vec<u32>,
    memo: HashMap<Node, ExprId>,
    symbols: Vec<Symbol>,
    symbol_ids: HashMap<String, SymbolId>,
    pub(crate) diff_memo: HashMap<(ExprId, SymbolId), ExprId>,
    /// The canonical order's comparisons of composite nodes, memoised (see [`order`]).
    order_memo: RefCell<HashMap<(ExprId, ExprId), std::cmp::Ordering>>,
    /// The symbols each node may have a nonzero derivative by (`Pool::dependencies`), memoised.
    pub(crate) deps_memo: crate::algebra::diff::DepsMemo,
    /// When set, `d(e, x)` in parsed text becomes a fresh intermediate recorded here, defined later as
    /// `∂e/∂x` (a declaration's derivatives must see the partials of its implicit dependents).
    pub(crate) deferred: Option<Vec<(SymbolId, ExprId, SymbolId)>>,
    pub(crate) zero: ExprId,
    pub(crate) one: ExprId,
}

impl Default for Pool {
    fn default() -> Self {
        Self::new()
    }
}

impl Pool {
    /// An empty pool.
    pub fn new() -> Pool {
        let mut pool = Pool {
            nodes: Vec::new(),
            heights: Vec::new(),
            memo: HashMap::default(),
            symbols: Vec::new(),
            symbol_ids: HashMap::default(),
            diff_memo: HashMap::default(),
            order_memo: RefCell::default(),
            deps_memo: Default::default(),
            deferred: None,
            zero: ExprId(0),
            one: ExprId(0),
        };
        pool.zero = pool.intern(Node::Num(Rational::zero()));
        pool.one = pool.intern(Node::Num(Rational::one()));
        pool
    }

    /// Number of nodes in the pool.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the pool holds no nodes (never: 0 and 1 are always present).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node of an id.
    pub fn node(&self, id: ExprId) -> &Node {
        &self.nodes[id.index()]
    }

    /// The height of an expression: 0 for a number or a symbol, else one more than its highest operand.
    pub fn height(&self, id: ExprId) -> u32 {
        self.heights[id.index()]
    }

    pub(crate) fn intern(&mut self, node: Node) -> ExprId {
        if let Some(&id) = self.memo.get(&node) {
            return id;
        }
        debug_assert!(node.children().iter().all(|c| c.index() < self.nodes.len()), "children-first order");
        let id = ExprId(u32::try_from(self.nodes.len()).expect("more than 2^32 nodes"));
        let height = node.children().iter().map(|c| self.heights[c.index()] + 1).max().unwrap_or(0);
        self.heights.push(height);
        self.nodes.push(node.clone());
        self.memo.insert(node, id);
        id
    }

    // ----- symbols -----

    /// Declares a symbol, or returns the existing one of that name.
    ///
    /// Returns [`AlgebraError::SymbolKindConflict`] when the name exists with another kind.
    pub fn declare(&mut self, name: &str, kind: SymbolKind) -> Result<SymbolId, AlgebraError> {
        if let Some(&id) = self.symbol_ids.get(name) {
            let existing = self.symbols[id.index()].kind;
            if existing != kind {
                return Err(AlgebraError::SymbolKindConflict { name: name.to_string(), existing, requested: kind });
            }
            return Ok(id);
        }
        let id = SymbolId(u32::try_from(self.symbols.len()).expect("more than 2^32 symbols"));
        self.symbols.push(Symbol { name: name.to_string(), kind, definition: None, partials: None });
        self.symbol_ids.insert(name.to_string(), id);
        Ok(id)
    }

    /// Declares a constant with an exact value. The value must contain only numbers and other constants.
    pub fn declare_constant(&mut self, name: &str, value: ExprId) -> Result<SymbolId, AlgebraError> {
        let id = self.declare(name, SymbolKind::Constant)?;
        let folded = self.fold_constants(value)?;
        if !self.free_symbols(folded).is_empty() {
            return Err(AlgebraError::NotConstant { name: name.to_string() });
        }
        match self.eval_exact_f64(folded) {
            Some(v) if v.is_finite() => {}
            _ => return Err(AlgebraError::NonFiniteConstant { name: name.to_string() }),
        }
        self.definition_changed(id);
        self.symbols[id.index()].definition = Some(folded);
        Ok(id)
    }

    /// Declares a named intermediate expression, or gives the intermediate of that name a new
    /// definition.
    pub fn declare_intermediate(&mut self, name: &str, definition: ExprId) -> Result<SymbolId, AlgebraError> {
        let id = self.declare(name, SymbolKind::Intermediate)?;
        self.definition_changed(id);
        self.symbols[id.index()].definition = Some(definition);
        Ok(id)
    }

    /// Gives the intermediate `id` its definition (replacing any earlier one).
    pub fn define(&mut self, id: SymbolId, definition: ExprId) {
        self.definition_changed(id);
        self.symbols[id.index()].definition = Some(definition);
    }

    /// A new intermediate defined as `definition`, named `name` or, when a symbol of that name exists
    /// (a user's `let h_x`, say, or another internal), `name_1`, `name_2`, ...: the derivation's own
    /// names never capture, nor redefine, a declared one.
    pub fn fresh_intermediate(&mut self, name: &str, definition: ExprId) -> SymbolId {
        let mut unique = name.to_string();
        let mut k = 0;
        while self.symbol_ids.contains_key(&unique) {
            k += 1;
            unique = format!("{name}_{k}");
        }
        let id = SymbolId(u32::try_from(self.symbols.len()).expect("more than 2^32 symbols"));
        self.symbols.push(Symbol {
            name: unique.clone(),
            kind: SymbolKind::Intermediate,
            definition: Some(definition),
            partials: None,
        });
        self.symbol_ids.insert(unique, id);
        id
    }

    /// Gives an intermediate the partial derivatives that differentiation uses for it (the implicit
    /// function theorem's `J = -Phi_x^-1 Phi_q` for dependents of nonlinear constraints). Clears the
    /// derivative memo, whose entries may have treated the symbol as independent.
    pub fn set_partials(&mut self, id: SymbolId, partials: Vec<(SymbolId, ExprId)>) {
        self.definition_changed(id);
        self.symbols[id.index()].partials = Some(partials);
        self.diff_memo.clear();
    }

    /// From now on, `d(e, x)` in parsed text is deferred (see [`Pool::take_deferred`]).
    pub fn defer_derivatives(&mut self) {
        self.deferred.get_or_insert_with(Vec::new);
    }

    /// The deferred derivatives `(symbol, e, x)` parsed so far; define each symbol as `∂e/∂x`.
    pub fn take_deferred(&mut self) -> Vec<(SymbolId, ExprId, SymbolId)> {
        self.deferred.as_mut().map(std::mem::take).unwrap_or_default()
    }

    /// The symbol of an id.
    pub fn symbol(&self, id: SymbolId) -> &Symbol {
        &self.symbols[id.index()]
    }

    /// The symbol of a name, if declared.
    pub fn lookup(&self, name: &str) -> Option<SymbolId> {
        self.symbol_ids.get(name).copied()
    }

    /// All symbols in declaration order.
    pub fn symbols(&self) -> impl Iterator<Item = (SymbolId, &Symbol)> {
        self.symbols.iter().enumerate().map(|(i, s)| (SymbolId(i as u32), s))
    }

    // ----- leaves -----

    /// The number 0.
    pub fn zero(&self) -> ExprId {
        self.zero
    }

    /// The number 1.
    pub fn one(&self) -> ExprId {
        self.one
    }

    /// An exact rational number.
    pub fn num(&mut self, value: Rational) -> ExprId {
        self.intern(Node::Num(value))
    }

    /// An integer.
    pub fn int(&mut self, value: i64) -> ExprId {
        self.num(int(value))
    }

    /// A symbol as an expression.
    pub fn sym(&mut self, id: SymbolId) -> ExprId {
        self.intern(Node::Sym(id))
    }

    /// The rational value of a number node.
    pub fn as_num(&self, id: ExprId) -> Option<&Rational> {
        match self.node(id) {
            Node::Num(r) => Some(r),
            _ => None,
        }
    }

    /// The symbol of a symbol node.
    pub fn as_sym(&self, id: ExprId) -> Option<SymbolId> {
        match self.node(id) {
            Node::Sym(s) => Some(*s),
            _ => None,
        }
    }

    // ----- queries -----

    /// The symbols that occur in `e` (not looking into definitions), sorted by id.
    pub fn free_symbols(&self, e: ExprId) -> Vec<SymbolId> {
        // A set of the nodes visited, not a flag per id below `e`: the cost follows the expression's
        // size, not the pool's (small expressions of a large pool are asked about often).
        let mut seen = crate::hash::FxHashSet::default();
        let mut out = Vec::new();
        let mut stack = vec![e];
        while let Some(x) = stack.pop() {
            if !seen.insert(x) {
                continue;
            }
            match self.node(x) {
                Node::Sym(s) => out.push(*s),
                n => stack.extend(n.children()),
            }
        }
        out.sort();
        out.dedup();
        out
    }

    /// True when `e` contains the symbol `s` (not looking into definitions).
    pub fn contains(&self, e: ExprId, s: SymbolId) -> bool {
        self.free_symbols(e).contains(&s)
    }

    /// The ids reachable from `roots`, in increasing (children-first) order.
    pub fn reachable(&self, roots: &[ExprId]) -> Vec<ExprId> {
        // As in `free_symbols`: the cost follows the number of nodes reached, not the pool's size.
        let mut seen = crate::hash::FxHashSet::default();
        let mut out = Vec::new();
        let mut stack: Vec<ExprId> = roots.to_vec();
        while let Some(x) = stack.pop() {
            if seen.insert(x) {
                out.push(x);
                stack.extend(self.node(x).children());
            }
        }
        out.sort_unstable();
        out
    }

    /// Number of distinct nodes reachable from `e`.
    pub fn dag_size(&self, e: ExprId) -> usize {
        self.reachable(&[e]).len()
    }

    /// Rebuilds `e` bottom-up, replacing each node by `f(pool, node, rebuilt children)`.
    /// Memoised over the DAG, so shared subexpressions are visited once.
    pub fn rebuild(&mut self, e: ExprId, f: &mut RebuildFn<'_>) -> Result<ExprId, AlgebraError> {
        let order = self.reachable(&[e]);
        let mut map: HashMap<ExprId, ExprId> = HashMap::with_capacity_and_hasher(order.len(), Default::default());
        for id in order {
            let node = self.node(id).clone();
            let kids: Vec<ExprId> = node.children().iter().map(|c| map[c]).collect();
            let new = match f(self, id, &kids)? {
                Some(r) => r,
                None => self.remake(&node, &kids)?,
            };
            map.insert(id, new);
        }
        Ok(map[&e])
    }

    /// The node `node` with its children replaced by `kids`, canonicalised.
    pub fn remake(&mut self, node: &Node, kids: &[ExprId]) -> Result<ExprId, AlgebraError> {
        Ok(match node {
            Node::Num(_) | Node::Sym(_) => self.intern(node.clone()),
            Node::Add(_) => self.add(kids),
            Node::Mul(_) => self.mul(kids),
            Node::Pow(_, e) => self.pow(kids[0], e)?,
            Node::Call(f, _) => self.call(*f, kids[0])?,
            Node::Atan2(_) => self.atan2(kids[0], kids[1]),
        })
    }

    /// Replaces every constant symbol by its exact value.
    pub fn fold_constants(&mut self, e: ExprId) -> Result<ExprId, AlgebraError> {
        self.rebuild(e, &mut |pool, id, _| {
            Ok(match pool.node(id) {
                Node::Sym(s) => {
                    let sym = pool.symbol(*s);
                    match (sym.kind, sym.definition) {
                        (SymbolKind::Constant, Some(v)) => Some(v),
                        _ => None,
                    }
                }
                _ => None,
            })
        })
    }

    /// Replaces every intermediate symbol by its definition, recursively.
    pub fn inline_intermediates(&mut self, e: ExprId) -> Result<ExprId, AlgebraError> {
        let mut cache: HashMap<SymbolId, ExprId> = HashMap::default();
        self.inline_rec(e, &mut cache, 0)
    }

    fn inline_rec(
        &mut self,
        e: ExprId,
        cache: &mut HashMap<SymbolId, ExprId>,
        depth: usize,
    ) -> Result<ExprId, AlgebraError> {
        if depth > 256 {
            return Err(AlgebraError::CyclicDefinition);
        }
        let syms: Vec<SymbolId> = self
            .free_symbols(e)
            .into_iter()
            .filter(|&s| self.symbol(s).kind == SymbolKind::Intermediate && self.symbol(s).definition.is_some())
            .collect();
        if syms.is_empty() {
            return Ok(e);
        }
        let mut map = Vec::new();
        for s in syms {
            let v = match cache.get(&s) {
                Some(&v) => v,
                None => {
                    let def = self.symbol(s).definition.expect("filtered");
                    let v = self.inline_rec(def, cache, depth + 1)?;
                    cache.insert(s, v);
                    v
                }
            };
            map.push((s, v));
        }
        self.subst(e, &map)
    }

    /// Exact value of an expression made of numbers only, as `f64` (`None` if symbols remain).
    pub fn eval_exact_f64(&self, e: ExprId) -> Option<f64> {
        if !self.free_symbols(e).is_empty() {
            return None;
        }
        let v = eval::eval_dag(self, e, &|_| None).ok()?;
        Some(v)
    }
}
