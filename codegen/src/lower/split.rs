//! The split of one SSA list into the parameter groupings (values that depend on the parameters only,
//! computed once per parameter set) and the state-dependent rest, which reads the groupings as inputs.

use super::ssa::{Inst, Ssa, Value};

/// Splits `ssa` in two: the values that depend only on the input slots `first_invariant..` (the
/// parameters) and are used by the rest become the outputs of the first list and inputs of the second.
pub(super) fn split_invariant(ssa: &Ssa, first_invariant: usize) -> (Ssa, Ssa) {
    let n = ssa.insts.len();
    let mut inv = vec![false; n];
    for (k, inst) in ssa.insts.iter().enumerate() {
        inv[k] = match inst {
            Inst::Input(i) => *i as usize >= first_invariant,
            Inst::Const(_) => true,
            other => other.operands().iter().all(|v| inv[v.index()]),
        };
    }
    let trivial = |k: usize| matches!(ssa.insts[k], Inst::Const(_));
    let mut hoist = vec![false; n];
    for (k, inst) in ssa.insts.iter().enumerate() {
        if !inv[k] {
            for v in inst.operands() {
                if inv[v.index()] && !trivial(v.index()) {
                    hoist[v.index()] = true;
                }
            }
        }
    }
    for (_, v) in &ssa.outputs {
        if inv[v.index()] && !trivial(v.index()) {
            hoist[v.index()] = true;
        }
    }
    // The groupings list: the invariant part, with the hoisted values as outputs.
    let mut groupings = Ssa {
        insts: Vec::new(),
        names: Vec::new(),
        inputs: ssa.inputs[first_invariant..].to_vec(),
        outputs: Vec::new(),
    };
    let mut gmap = vec![Value(u32::MAX); n];
    let mut hoisted: Vec<usize> = Vec::new();
    for k in 0..n {
        if !inv[k] {
            continue;
        }
        let inst = match ssa.insts[k] {
            Inst::Input(i) => Inst::Input(i - first_invariant as u32),
            other => remap(&other, &gmap),
        };
        gmap[k] = Value(groupings.insts.len() as u32);
        groupings.insts.push(inst);
        groupings.names.push(ssa.names[k].clone());
        if hoist[k] {
            let name = ssa.names[k].clone().unwrap_or_else(|| format!("k{}", hoisted.len()));
            groupings.names[gmap[k].index()] = Some(name.clone());
            groupings.outputs.push((name, gmap[k]));
            hoisted.push(k);
        }
    }
    groupings.dead_code_elimination();
    // The main list: state inputs, then one input per grouping.
    let mut main = Ssa {
        insts: Vec::new(),
        names: Vec::new(),
        inputs: ssa.inputs[..first_invariant].to_vec(),
        outputs: Vec::new(),
    };
    let mut mmap = vec![Value(u32::MAX); n];
    for k in 0..n {
        if let (false, Inst::Input(i)) = (inv[k], ssa.insts[k]) {
            mmap[k] = Value(main.insts.len() as u32);
            main.insts.push(Inst::Input(i));
            main.names.push(ssa.names[k].clone());
        }
    }
    for (slot, &k) in hoisted.iter().enumerate() {
        let name = groupings.outputs[slot].0.clone();
        main.inputs.push(name.clone());
        mmap[k] = Value(main.insts.len() as u32);
        main.insts.push(Inst::Input((first_invariant + slot) as u32));
        main.names.push(Some(name));
    }
    for k in 0..n {
        if mmap[k].0 != u32::MAX {
            continue;
        }
        if inv[k] && !trivial(k) {
            continue; // invariant and not used by state-dependent code
        }
        if !inv[k] || trivial(k) {
            mmap[k] = Value(main.insts.len() as u32);
            main.insts.push(remap(&ssa.insts[k], &mmap));
            main.names.push(ssa.names[k].clone());
        }
    }
    main.outputs = ssa.outputs.iter().map(|(name, v)| (name.clone(), mmap[v.index()])).collect();
    main.dead_code_elimination();
    (groupings, main)
}

fn remap(inst: &Inst, map: &[Value]) -> Inst {
    inst.map_operands(|v| map[v.index()])
}
