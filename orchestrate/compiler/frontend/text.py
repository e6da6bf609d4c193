"""Names and readable text: the wrapper's names, equations and expressions as Modelica text for the
one-line error messages, and the check that a description or unit fits ``modelDescription.xml``."""

from __future__ import annotations


WRAPPER = "WMRBuildWrapper_"
TOP = "_top"

# Modelica names that pymoca passes to CasADi verbatim but CasADi spells differently.
CASADI_NAMES = {"asin": "arcsin", "acos": "arccos", "atan": "arctan", "atan2": "__arctan2__"}
_MODELICA_NAMES = {v: k for k, v in CASADI_NAMES.items()}


_PRECEDENCE = {"or": 1, "and": 2, "not": 3, "<": 4, "<=": 4, ">": 4, ">=": 4, "==": 4,
               "<>": 4, "+": 5, "-": 5, "*": 6, "/": 6, "^": 7}


def strip_top(name: str) -> str:
    return name[len(TOP) + 1:] if name.startswith(TOP + ".") else name


def expr_text(node, parent_prec: int = 0) -> str:
    from pymoca import ast

    if isinstance(node, ast.Primary):
        v = node.value
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        return "" if v is None else (f"{v:g}" if isinstance(v, float) else str(v))
    if isinstance(node, ast.ComponentRef):
        name = strip_top(node.name)
        idx = [i for ilist in node.indices for i in ilist if i is not None]
        if idx:
            name += "[" + ", ".join(expr_text(i) for i in idx) + "]"
        for c in node.child:
            name += "." + expr_text(c)
        return name
    if isinstance(node, ast.Array):
        return "{" + ", ".join(expr_text(v) for v in node.values) + "}"
    if isinstance(node, ast.IfExpression):
        parts = []
        for i, (c, e) in enumerate(zip(node.conditions, node.expressions)):
            parts.append(("if " if i == 0 else "elseif ") + f"{expr_text(c)} then {expr_text(e)}")
        text = " ".join(parts) + f" else {expr_text(node.expressions[-1])}"
        return f"({text})" if parent_prec else text
    if isinstance(node, ast.Function):
        return f"{node.name}(" + ", ".join(expr_text(a) for a in node.arguments) + ")"
    if isinstance(node, ast.Expression):
        op = node.operator.name if isinstance(node.operator, ast.ComponentRef) else node.operator
        args = node.operands
        prec = _PRECEDENCE.get(op.lstrip(".") if isinstance(op, str) else op)
        if prec is not None and len(args) == 2:
            sep = " " if prec < 6 else ""
            text = f"{expr_text(args[0], prec)}{sep}{op}{sep}{expr_text(args[1], prec + 1)}"
        elif prec is not None and len(args) == 1:
            text = f"{op}{' ' if op == 'not' else ''}{expr_text(args[0], 8)}"
            prec = 8
        else:
            op = _MODELICA_NAMES.get(str(op), str(op))
            return f"{strip_top(op)}(" + ", ".join(expr_text(a) for a in args) + ")"
        return f"({text})" if prec < parent_prec else text
    return str(node)


def equation_text(eq) -> str:
    from pymoca import ast

    if isinstance(eq, ast.Equation):
        return f"{expr_text(eq.left)} = {expr_text(eq.right)}"
    if isinstance(eq, (ast.IfEquation, ast.WhenEquation)):
        kind = "if" if isinstance(eq, ast.IfEquation) else "when"
        first = eq.blocks[0][0] if eq.blocks and eq.blocks[0] else None
        return (f"{kind} {expr_text(eq.conditions[0])} then "
                f"{equation_text(first) if first is not None else ''} ...")
    if isinstance(eq, ast.ForEquation):
        return "for ... loop " + "; ".join(equation_text(e) for e in eq.equations)
    return expr_text(eq)


def one_line(msg) -> str:
    return " ".join(str(msg).split())


_XML_FORBIDDEN = {c for c in range(32) if c not in (9, 10, 13)}


def xml_text(text: str, what: str, fail) -> str:
    """``text`` (a description or unit, escapes already replaced) if ``modelDescription.xml`` can carry
    it; XML 1.0 has no control characters other than tab, newline and carriage return."""
    bad = next((ch for ch in text if ord(ch) in _XML_FORBIDDEN), None)
    if bad is not None:
        fail(f"{what} holds the control character U+{ord(bad):04X} (from a Modelica escape such as \\a, \\b, "
             f"\\f or \\v), which modelDescription.xml cannot carry")
    return text
