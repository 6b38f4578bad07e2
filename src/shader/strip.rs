//! The shader without an effect's code: the override becomes a `const`, naga parses that,
//! every branch on a constant condition is replaced by the branch taken, unused functions are
//! compacted away and the module is written back as WGSL. `punos bench effects` compares the
//! specialised pipeline with this build.

use super::{CompiledShader, ParamError, ParamKind, ParamValue};
use naga::{Block, Expression, Literal, Statement};

#[derive(Debug, thiserror::Error)]
pub enum StripError {
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("building the shader without `{effect}`: {reason}")]
    Build { effect: String, reason: String },
}

/// An effect's value as WGSL source: `true`, `false` or the option's index (`2u`).
fn wgsl_value(kind: &ParamKind, value: &ParamValue) -> Option<String> {
    match (kind, value) {
        (ParamKind::Toggle { .. }, ParamValue::Bool(b)) => Some(b.to_string()),
        (ParamKind::Choice { options, .. }, ParamValue::Text(t)) => {
            options.iter().position(|o| o == t).map(|i| format!("{i}u"))
        }
        _ => None,
    }
}

/// The shader with effect `name` fixed at `value` and the code of its other values deleted:
/// "the shader without it", to compare the specialised pipeline with.
pub fn without_effect(
    shader: &CompiledShader,
    name: &str,
    value: &ParamValue,
) -> Result<CompiledShader, StripError> {
    let fail = |reason: String| StripError::Build {
        effect: name.to_string(),
        reason,
    };
    let effect = shader
        .layout
        .effect(name)
        .ok_or_else(|| fail("the shader has no such effect".into()))?;
    let literal = wgsl_value(&effect.field.kind, &effect.field.check(value)?)
        .ok_or_else(|| fail(format!("{value:?} is not a value of this effect")))?;
    // `override NAME: T = V;` -> `const NAME: T = value;`
    let decl = format!("override {name}:");
    let start = shader
        .source
        .find(&decl)
        .ok_or_else(|| fail(format!("no `{decl}` declaration in the source")))?;
    let end = start
        + shader.source[start..]
            .find(';')
            .ok_or_else(|| fail("unterminated declaration".into()))?;
    let ty = shader.source[start + decl.len()..end]
        .split('=')
        .next()
        .unwrap_or_default()
        .trim();
    let source = format!(
        "{}const {name}: {ty} = {literal}{}",
        &shader.source[..start],
        &shader.source[end..]
    );
    let mut module =
        naga::front::wgsl::parse_str(&source).map_err(|e| fail(e.emit_to_string(&source)))?;
    let (constants, globals) = (&module.constants, &module.global_expressions);
    let functions = module
        .functions
        .iter_mut()
        .map(|(_, f)| f)
        .chain(module.entry_points.iter_mut().map(|ep| &mut ep.function));
    for f in functions {
        prune_block(&mut f.body, &f.expressions, constants, globals);
        forget_dead_names(f);
    }
    naga::compact::compact(&mut module, naga::compact::KeepUnused::No);
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .map_err(|e| fail(format!("{e:?}")))?;
    let wgsl =
        naga::back::wgsl::write_string(&module, &info, naga::back::wgsl::WriterFlags::empty())
            .map_err(|e| fail(e.to_string()))?;
    // The layout stays the shader's, less the effect that is now a constant (the renderer
    // passes a value for every listed effect, and naga refuses unknown ones).
    let mut layout = shader.layout.clone();
    layout.effects.retain(|e| e.field.name != name);
    Ok(CompiledShader {
        hash: super::source_hash(&wgsl),
        source: wgsl,
        user_source: shader.user_source.clone(),
        layout,
        pattern: shader.pattern.clone(),
    })
}

/// The value of a boolean expression made only of literals and constants (`!c`, `c == 2u`).
fn const_bool(
    h: naga::Handle<Expression>,
    exprs: &naga::Arena<Expression>,
    constants: &naga::Arena<naga::Constant>,
    globals: &naga::Arena<Expression>,
) -> Option<bool> {
    match const_literal(&exprs[h], exprs, constants, globals)? {
        Literal::Bool(b) => Some(b),
        _ => None,
    }
}

fn const_literal(
    e: &Expression,
    exprs: &naga::Arena<Expression>,
    constants: &naga::Arena<naga::Constant>,
    globals: &naga::Arena<Expression>,
) -> Option<Literal> {
    use naga::{BinaryOperator as B, UnaryOperator as U};
    let sub = |h: naga::Handle<Expression>| const_literal(&exprs[h], exprs, constants, globals);
    match e {
        Expression::Literal(l) => Some(*l),
        Expression::Constant(c) => {
            const_literal(&globals[constants[*c].init], globals, constants, globals)
        }
        Expression::Unary {
            op: U::LogicalNot,
            expr,
        } => match sub(*expr)? {
            Literal::Bool(b) => Some(Literal::Bool(!b)),
            _ => None,
        },
        Expression::Binary { op, left, right } => {
            let (l, r) = (sub(*left)?, sub(*right)?);
            match (op, l, r) {
                (B::Equal, l, r) => Some(Literal::Bool(l == r)),
                (B::NotEqual, l, r) => Some(Literal::Bool(l != r)),
                (B::LogicalAnd, Literal::Bool(a), Literal::Bool(b)) => Some(Literal::Bool(a && b)),
                (B::LogicalOr, Literal::Bool(a), Literal::Bool(b)) => Some(Literal::Bool(a || b)),
                _ => None,
            }
        }
        _ => None,
    }
}

/// Drops the names of expressions whose statements were pruned: compaction keeps named
/// expressions, and the validator refuses one that no statement evaluates any more.
fn forget_dead_names(f: &mut naga::Function) {
    fn defined(block: &Block, out: &mut std::collections::HashSet<naga::Handle<Expression>>) {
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

/// Replaces every `if` on a constant condition by the branch it takes, recursively.
fn prune_block(
    block: &mut Block,
    exprs: &naga::Arena<Expression>,
    constants: &naga::Arena<naga::Constant>,
    globals: &naga::Arena<Expression>,
) {
    let old = std::mem::take(block);
    for (statement, span) in old.span_into_iter() {
        let statement = match statement {
            Statement::If {
                condition,
                mut accept,
                mut reject,
            } => match const_bool(condition, exprs, constants, globals) {
                Some(taken) => {
                    let mut kept = if taken { accept } else { reject };
                    prune_block(&mut kept, exprs, constants, globals);
                    Statement::Block(kept)
                }
                None => {
                    prune_block(&mut accept, exprs, constants, globals);
                    prune_block(&mut reject, exprs, constants, globals);
                    Statement::If {
                        condition,
                        accept,
                        reject,
                    }
                }
            },
            Statement::Block(mut b) => {
                prune_block(&mut b, exprs, constants, globals);
                Statement::Block(b)
            }
            Statement::Loop {
                mut body,
                mut continuing,
                break_if,
            } => {
                prune_block(&mut body, exprs, constants, globals);
                prune_block(&mut continuing, exprs, constants, globals);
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
                    prune_block(&mut case.body, exprs, constants, globals);
                }
                Statement::Switch { selector, cases }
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
