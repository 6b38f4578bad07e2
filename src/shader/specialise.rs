//! A pipeline's own program: the weave program with the effect set decided in naga's IR, so
//! the driver compiles the set's code alone. [`super::strip`] deletes one effect's code the
//! same way.

use naga::{Arena, Block, Expression, Handle, Literal, Statement};
use std::collections::HashMap;

/// The program for one pipeline: every override at its value in `constants`, only the
/// `entry_points` named, every branch on an effect replaced by the branch taken and what only
/// the others called compacted away. The driver then compiles the effect set's code alone
/// (lavapipe inlines every function called, taken or not, before it folds a constant), and
/// the code of an effect that is off is absent, not only skipped.
pub fn specialised(
    module: &naga::Module,
    info: &naga::valid::ModuleInfo,
    constants: &[(String, f64)],
    entry_points: &[&str],
) -> Result<naga::Module, String> {
    let values: naga::back::PipelineConstants =
        constants.iter().map(|(n, v)| (n.clone(), *v)).collect();
    let (processed, _) =
        naga::back::pipeline_constants::process_overrides(module, info, None, &values)
            .map_err(|e| e.to_string())?;
    let mut module = processed.into_owned();
    module
        .entry_points
        .retain(|ep| entry_points.contains(&ep.name.as_str()));
    prune_module(&mut module);
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| format!("{e:?}"))?;
    Ok(module)
}

/// What a program of some entry points can depend on: the overrides (effects) they read,
/// by name, and the byte ranges of the `params` uniform they read, wherever in what they call.
#[derive(Clone, Debug, PartialEq)]
pub struct Reads {
    pub overrides: Vec<String>,
    pub params: Vec<std::ops::Range<u32>>,
}

impl Reads {
    /// The bytes of the uniform buffer `params` (as [`super::ParamLayout::encode`] lays it)
    /// that these entry points read: what their result depends on among the parameters.
    pub fn params_key(&self, params: &[u8]) -> Vec<u8> {
        self.params
            .iter()
            .flat_map(|r| params.get(r.start as usize..r.end as usize).unwrap_or(&[]))
            .copied()
            .collect()
    }
}

/// What `entry_points` read (see [`Reads`]): the module kept to them and compacted, then the
/// overrides left and the members of the `params` uniform its expressions reach. A member
/// read only as part of the whole struct counts whole, as does any use of the uniform other
/// than a member's access.
pub fn reads(module: &naga::Module, entry_points: &[&str]) -> Reads {
    let mut module = module.clone();
    module
        .entry_points
        .retain(|ep| entry_points.contains(&ep.name.as_str()));
    naga::compact::compact(&mut module, naga::compact::KeepUnused::No);
    let overrides = module
        .overrides
        .iter()
        .filter_map(|(_, o)| o.name.clone())
        .collect();
    Reads {
        overrides,
        params: params_read(&module),
    }
}

/// The byte ranges of the `params` uniform's members that `module`'s functions access.
fn params_read(module: &naga::Module) -> Vec<std::ops::Range<u32>> {
    let Some((global, var)) = module
        .global_variables
        .iter()
        .find(|(_, v)| v.name.as_deref() == Some("params"))
    else {
        return Vec::new();
    };
    let naga::TypeInner::Struct { members, span } = &module.types[var.ty].inner else {
        let whole = 0..module.types[var.ty].inner.size(module.to_ctx());
        return std::iter::once(whole).collect();
    };
    let functions = module
        .functions
        .iter()
        .map(|(_, f)| f)
        .chain(module.entry_points.iter().map(|ep| &ep.function));
    let mut read = vec![false; members.len()];
    for f in functions {
        let is_params = |h: Handle<Expression>| matches!(f.expressions[h], Expression::GlobalVariable(g) if g == global);
        for (_, e) in f.expressions.iter() {
            match *e {
                Expression::AccessIndex { base, index } if is_params(base) => {
                    if let Some(r) = read.get_mut(index as usize) {
                        *r = true;
                    }
                }
                Expression::Load { pointer: base } | Expression::Access { base, .. }
                    if is_params(base) =>
                {
                    read.iter_mut().for_each(|r| *r = true);
                }
                _ => {}
            }
        }
    }
    let ends: Vec<u32> = members
        .iter()
        .skip(1)
        .map(|m| m.offset)
        .chain(std::iter::once(*span))
        .collect();
    let mut ranges: Vec<std::ops::Range<u32>> = Vec::new();
    for ((member, end), read) in members.iter().zip(ends).zip(read) {
        if !read {
            continue;
        }
        match ranges.last_mut() {
            Some(last) if last.end == member.offset => last.end = end,
            _ => ranges.push(member.offset..end),
        }
    }
    ranges
}

/// Every `if` on a constant condition replaced by the branch it takes, in every function,
/// then whatever no entry point reaches any more compacted away.
pub(super) fn prune_module(module: &mut naga::Module) {
    let (constants, globals) = (&module.constants, &module.global_expressions);
    let functions = module
        .functions
        .iter_mut()
        .map(|(_, f)| f)
        .chain(module.entry_points.iter_mut().map(|ep| &mut ep.function));
    for f in functions {
        let mut pruner = Pruner {
            exprs: &f.expressions,
            constants,
            globals,
            known: HashMap::new(),
            loaded: HashMap::new(),
        };
        pruner.block(&mut f.body);
        forget_dead_names(f);
    }
    naga::compact::compact(module, naga::compact::KeepUnused::No);
}

/// Decides the branches of one function's `if`s, in the order the function runs.
///
/// WGSL's `a && b` inside a function is lowered to a temporary: `if a { t = b } else { t =
/// false }`, then `if t`. So besides literals and constants the pruner follows the values
/// stored in local variables: the last value stored where it is a constant and the store
/// certainly ran before the load.
struct Pruner<'a> {
    exprs: &'a Arena<Expression>,
    constants: &'a Arena<naga::Constant>,
    globals: &'a Arena<Expression>,
    /// Locals whose last store, on every path to here, was this constant.
    known: HashMap<Handle<naga::LocalVariable>, Literal>,
    /// Loads of such locals, with the value they read where they were evaluated.
    loaded: HashMap<Handle<Expression>, Literal>,
}

impl Pruner<'_> {
    /// The value of an expression made only of literals, constants and loads of known
    /// locals (`!c`, `c == 2u`, `t && c`).
    fn literal(&self, h: Handle<Expression>) -> Option<Literal> {
        self.literal_in(h, self.exprs)
    }

    fn literal_in(&self, h: Handle<Expression>, exprs: &Arena<Expression>) -> Option<Literal> {
        use naga::{BinaryOperator as B, UnaryOperator as U};
        let local = std::ptr::eq(exprs, self.exprs);
        match &exprs[h] {
            Expression::Literal(l) => Some(*l),
            Expression::Constant(c) => self.literal_in(self.constants[*c].init, self.globals),
            Expression::Load { .. } if local => self.loaded.get(&h).copied(),
            Expression::Unary {
                op: U::LogicalNot,
                expr,
            } => match self.literal_in(*expr, exprs)? {
                Literal::Bool(b) => Some(Literal::Bool(!b)),
                _ => None,
            },
            Expression::Binary { op, left, right } => {
                let (l, r) = (
                    self.literal_in(*left, exprs),
                    self.literal_in(*right, exprs),
                );
                match (op, l, r) {
                    // One side decides these, whatever the other is.
                    (B::LogicalAnd, Some(Literal::Bool(false)), _)
                    | (B::LogicalAnd, _, Some(Literal::Bool(false))) => Some(Literal::Bool(false)),
                    (B::LogicalOr, Some(Literal::Bool(true)), _)
                    | (B::LogicalOr, _, Some(Literal::Bool(true))) => Some(Literal::Bool(true)),
                    (B::LogicalAnd, Some(Literal::Bool(a)), Some(Literal::Bool(b))) => {
                        Some(Literal::Bool(a && b))
                    }
                    (B::LogicalOr, Some(Literal::Bool(a)), Some(Literal::Bool(b))) => {
                        Some(Literal::Bool(a || b))
                    }
                    (B::Equal, Some(l), Some(r)) => Some(Literal::Bool(l == r)),
                    (B::NotEqual, Some(l), Some(r)) => Some(Literal::Bool(l != r)),
                    _ => None,
                }
            }
            _ => None,
        }
    }

    fn local_of(&self, pointer: Handle<Expression>) -> Option<Handle<naga::LocalVariable>> {
        match self.exprs[pointer] {
            Expression::LocalVariable(v) => Some(v),
            _ => None,
        }
    }

    /// Forgets the locals a statement may store into (they may or may not have run).
    fn forget_stored(&mut self, block: &Block) {
        for statement in block.iter() {
            match statement {
                Statement::Store { pointer, .. } => {
                    if let Some(v) = self.local_of(*pointer) {
                        self.known.remove(&v);
                    }
                }
                // A pointer to a local handed to a function.
                Statement::Call { arguments, .. } => {
                    for a in arguments {
                        if let Some(v) = self.local_of(*a) {
                            self.known.remove(&v);
                        }
                    }
                }
                Statement::Block(b) => self.forget_stored(b),
                Statement::If { accept, reject, .. } => {
                    self.forget_stored(accept);
                    self.forget_stored(reject);
                }
                Statement::Loop {
                    body, continuing, ..
                } => {
                    self.forget_stored(body);
                    self.forget_stored(continuing);
                }
                Statement::Switch { cases, .. } => {
                    for case in cases {
                        self.forget_stored(&case.body);
                    }
                }
                _ => {}
            }
        }
    }

    /// A nested block that may or may not run: pruned with what is known on entry, and what
    /// it may store forgotten after it.
    fn maybe(&mut self, block: &mut Block) {
        let on_entry = self.known.clone();
        self.block(block);
        self.known = on_entry;
        self.forget_stored(block);
    }

    /// Replaces every `if` on a constant condition in `block` by the branch it takes.
    fn block(&mut self, block: &mut Block) {
        let old = std::mem::take(block);
        for (statement, span) in old.span_into_iter() {
            let statement = match statement {
                Statement::Emit(range) => {
                    for h in range.clone() {
                        if let Expression::Load { pointer } = self.exprs[h] {
                            if let Some(value) =
                                self.local_of(pointer).and_then(|v| self.known.get(&v))
                            {
                                self.loaded.insert(h, *value);
                            }
                        }
                    }
                    Statement::Emit(range)
                }
                Statement::Store { pointer, value } => {
                    if let Some(v) = self.local_of(pointer) {
                        match self.literal(value) {
                            Some(l) => self.known.insert(v, l),
                            None => self.known.remove(&v),
                        };
                    }
                    Statement::Store { pointer, value }
                }
                Statement::If {
                    condition,
                    mut accept,
                    mut reject,
                } => match self.literal(condition) {
                    Some(Literal::Bool(taken)) => {
                        let mut kept = if taken { accept } else { reject };
                        self.block(&mut kept);
                        Statement::Block(kept)
                    }
                    _ => {
                        let on_entry = self.known.clone();
                        self.block(&mut accept);
                        self.known = on_entry.clone();
                        self.block(&mut reject);
                        self.known = on_entry;
                        self.forget_stored(&accept);
                        self.forget_stored(&reject);
                        Statement::If {
                            condition,
                            accept,
                            reject,
                        }
                    }
                },
                Statement::Block(mut b) => {
                    self.block(&mut b);
                    Statement::Block(b)
                }
                Statement::Loop {
                    mut body,
                    mut continuing,
                    break_if,
                } => {
                    // A later pass through the body sees what an earlier one stored.
                    self.forget_stored(&body);
                    self.forget_stored(&continuing);
                    self.maybe(&mut body);
                    self.maybe(&mut continuing);
                    Statement::Loop {
                        body,
                        continuing,
                        break_if,
                    }
                }
                Statement::Switch {
                    selector,
                    mut cases,
                } => {
                    for case in &mut cases {
                        self.maybe(&mut case.body);
                    }
                    Statement::Switch { selector, cases }
                }
                Statement::Call {
                    function,
                    arguments,
                    result,
                } => {
                    for a in &arguments {
                        if let Some(v) = self.local_of(*a) {
                            self.known.remove(&v);
                        }
                    }
                    Statement::Call {
                        function,
                        arguments,
                        result,
                    }
                }
                other => other,
            };
            let ends = always_leaves(&statement);
            block.push(statement, span);
            if ends {
                // What follows can never run: it is code of the pruned branch's other side.
                break;
            }
        }
    }
}

/// Drops the names of expressions whose statements were pruned: compaction keeps named
/// expressions, and the validator refuses one that no statement evaluates any more.
fn forget_dead_names(f: &mut naga::Function) {
    fn defined(block: &Block, out: &mut std::collections::HashSet<Handle<Expression>>) {
        for statement in block.iter() {
            match statement {
                Statement::Emit(range) => out.extend(range.clone()),
                Statement::Call {
                    result: Some(r), ..
                } => {
                    out.insert(*r);
                }
                Statement::Block(b) => defined(b, out),
                Statement::If { accept, reject, .. } => {
                    defined(accept, out);
                    defined(reject, out);
                }
                Statement::Loop {
                    body, continuing, ..
                } => {
                    defined(body, out);
                    defined(continuing, out);
                }
                Statement::Switch { cases, .. } => {
                    for case in cases {
                        defined(&case.body, out);
                    }
                }
                _ => {}
            }
        }
    }
    let mut live = std::collections::HashSet::new();
    defined(&f.body, &mut live);
    let exprs = &f.expressions;
    f.named_expressions
        .retain(|h, _| live.contains(h) || exprs[*h].needs_pre_emit());
}

/// Whether a statement always returns or discards (what follows it is unreachable).
fn always_leaves(statement: &Statement) -> bool {
    match statement {
        Statement::Return { .. } | Statement::Kill => true,
        Statement::Block(b) => b.last().is_some_and(always_leaves),
        Statement::If { accept, reject, .. } => {
            accept.last().is_some_and(always_leaves) && reject.last().is_some_and(always_leaves)
        }
        _ => false,
    }
}
