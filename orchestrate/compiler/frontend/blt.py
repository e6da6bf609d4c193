"""Structural analysis and solve: matching, over-determined sets, BLT blocks, and the symbolic solve of
every block that is linear in its own unknowns."""

from __future__ import annotations

import casadi as ca

from .dae import Dae


def _max_matching(adj: list[list[int]], n_vars: int) -> list[int]:
    """Maximum bipartite matching equations -> unknowns; ``match_of_var[v] = eq or -1``.

    Duff's MC21 (ACM TOMS 7, 1981): for every equation a depth-first search of alternating
    paths, each equation looking first for an unmatched unknown of its own (the cheap
    assignment; a matched unknown stays matched, so each equation's look-ahead pointer only
    moves forward) before following a matched one. Unknowns are marked visited per search by a
    stamp, so a chain of ``n`` equations costs ``O(n)``, not ``O(n^2)``.
    """
    match_of_var = [-1] * n_vars
    stamp = [-1] * n_vars
    look = [0] * len(adj)
    for root in range(len(adj)):
        path, via, pos = [root], [], [0]
        while path:
            eq = path[-1]
            row, k = adj[eq], look[eq]
            while k < len(row) and match_of_var[row[k]] != -1:
                k += 1
            look[eq] = k
            if k < len(row):              # a free unknown: augment along the path
                match_of_var[row[k]] = eq
                for i, v in enumerate(via):
                    match_of_var[v] = path[i]
                break
            i = pos[-1]
            while i < len(row) and stamp[row[i]] == root:
                i += 1
            if i == len(row):             # a dead end: back up
                path.pop()
                pos.pop()
                if via:
                    via.pop()
                continue
            v = row[i]
            stamp[v] = root
            pos[-1] = i + 1
            via.append(v)
            path.append(match_of_var[v])
            pos.append(0)
    return match_of_var


def _overdetermined(adj, match_of_var, n_eqs) -> tuple[list[int], list[int]]:
    """Equations and unknowns reachable by alternating paths from unmatched equations."""
    matched_eqs = set(m for m in match_of_var if m >= 0)
    eq_seen = [e for e in range(n_eqs) if e not in matched_eqs]
    todo, eqs, vars_ = list(eq_seen), set(eq_seen), set()
    while todo:
        e = todo.pop()
        for v in adj[e]:
            if v not in vars_:
                vars_.add(v)
                m = match_of_var[v]
                if m >= 0 and m not in eqs:
                    eqs.add(m)
                    todo.append(m)
    return sorted(eqs), sorted(vars_)


def _tarjan_blocks(adj, eq_of_var, var_of_eq) -> list[list[int]]:
    """Strongly connected components of the equation graph, dependencies first.

    Equation ``e`` depends on equation ``eq_of_var[v]`` for every unknown ``v`` it
    contains other than its own matched unknown.
    """
    n = len(adj)
    index, low, on_stack = [-1] * n, [0] * n, [False] * n
    stack, blocks, counter = [], [], 0
    for root in range(n):
        if index[root] != -1:
            continue
        work = [(root, iter(adj[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack[root] = True
        while work:
            e, it = work[-1]
            advanced = False
            for v in it:
                w = eq_of_var[v]
                if w == e:
                    continue
                if index[w] == -1:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack[w] = True
                    work.append((w, iter(adj[w])))
                    advanced = True
                    break
                if on_stack[w]:
                    low[e] = min(low[e], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[e])
            if low[e] == index[e]:
                block = []
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    block.append(w)
                    if w == e:
                        break
                blocks.append(sorted(block))
    return blocks


def solve_blt(dae: Dae, known: list[ca.SX], fail) -> dict[str, ca.SX]:
    """Solve the residuals for ``[der(x); z]``; ``{unknown name: expression in known}``."""
    unknown_syms = dae.der_syms + dae.alg_syms
    unknown_names = [f"der({s})" for s in dae.states] + dae.algebraics
    g = ca.vertcat(*dae.residuals) if dae.residuals else ca.SX(0, 1)
    w = ca.vertcat(*unknown_syms) if unknown_syms else ca.SX(0, 1)
    n_eqs, n_vars = g.numel(), w.numel()
    sp = ca.jacobian(g, w).sparsity() if n_eqs and n_vars else ca.Sparsity(n_eqs, n_vars)
    # adj: the unknowns an equation can be solved for (structural Jacobian); deps: every
    # unknown it references, including those inside if-conditions (for the block order)
    adj = [[] for _ in range(n_eqs)]
    for r, c in zip(*sp.get_triplet()):
        adj[r].append(c)
    index_of = {s.name(): i for i, s in enumerate(unknown_syms)}
    deps = [sorted({index_of[s.name()] for s in ca.symvar(res) if s.name() in index_of}
                   | set(adj[e])) for e, res in enumerate(dae.residuals)]

    def eqs_text(eqs, limit=4):
        shown = "; ".join(f"'{dae.residual_text[e]}'" for e in eqs[:limit])
        return shown + (f"; ... ({len(eqs)} equations)" if len(eqs) > limit else "")

    match_of_var = _max_matching(adj, n_vars)
    _check_structure(adj, match_of_var, n_eqs, unknown_names, eqs_text, fail)
    var_of_eq = [-1] * n_eqs
    for v, e in enumerate(match_of_var):
        var_of_eq[e] = v
    blocks = _tarjan_blocks(deps, match_of_var, var_of_eq)
    solved = _solve_blocks(dae, blocks, var_of_eq, unknown_syms, unknown_names, eqs_text, fail)
    everything = ca.vertcat(*solved.values()) if solved else ca.SX(0, 1)
    leftover = {s.name() for s in ca.symvar(everything)} - {k.name() for k in known}
    if leftover:  # cannot happen for a correct BLT order; guard the invariant
        fail("internal error: unsolved symbols " + ", ".join(sorted(leftover)))
    return {name: solved[sym.name()] for name, sym in zip(unknown_names, unknown_syms)}


def _check_structure(adj, match_of_var: list[int], n_eqs: int, unknown_names: list[str], eqs_text, fail) -> None:
    """Refuse an under-determined or structurally singular system (one the matching leaves unmatched)."""
    n_vars = len(match_of_var)
    unmatched_vars = [v for v in range(n_vars) if match_of_var[v] == -1]
    if n_eqs == n_vars and not unmatched_vars:
        return
    over_eqs, over_vars = _overdetermined(adj, match_of_var, n_eqs)
    if n_eqs < n_vars and not over_eqs:
        missing = ", ".join(unknown_names[v] for v in unmatched_vars[:6])
        fail(f"underdetermined: {n_eqs} equations for {n_vars} unknowns; no equation "
             f"determines {missing}")
    empty = [e for e in over_eqs if not adj[e]]
    if empty:
        fail(f"structurally singular DAE: {eqs_text(empty)} "
             f"{'involves' if len(empty) == 1 else 'involve'} no unknown, only states, "
             f"inputs and parameters (a constraint between states: index > 1, and there "
             f"is no index reduction; or a redundant equation)")
    names = ", ".join(unknown_names[v] for v in over_vars[:6])
    fail(f"structurally singular DAE: {eqs_text(over_eqs)} over-determine "
         f"{names or 'nothing'} (index > 1, and there is no index reduction; or "
         f"missing/redundant equations)")


def _solve_blocks(dae: Dae, blocks: list[list[int]], var_of_eq: list[int], unknown_syms: list[ca.SX],
                  unknown_names: list[str], eqs_text, fail) -> dict[str, ca.SX]:
    """``{unknown symbol's name: its solution}``, block by block in the BLT order.

    Each block's residuals, their Jacobian in the block's unknowns and their value at zero are
    formed on the raw residuals (a few nodes) and the earlier blocks' solutions substituted in
    one call afterwards: working on the substituted residuals instead would walk every earlier
    solution again (quadratic in the length of a chain of algebraic links).
    """
    solved: dict[str, ca.SX] = {}
    for block in blocks:
        vars_ = [var_of_eq[e] for e in block]
        raw = ca.vertcat(*[dae.residuals[e] for e in block])
        wb = ca.vertcat(*[unknown_syms[v] for v in vars_])
        jac_raw = ca.jacobian(raw, wb)
        raw0 = ca.substitute(raw, wb, ca.SX.zeros(wb.shape))
        earlier = [s for s in ca.symvar(raw) if s.name() in solved]
        if earlier:
            jac, g0 = ca.substitute([jac_raw, raw0], earlier, [solved[s.name()] for s in earlier])
        else:
            jac, g0 = jac_raw, raw0
        if ca.depends_on(jac_raw, wb) and ca.depends_on(jac, wb):
            names = ", ".join(unknown_names[v] for v in vars_[:6])
            fail(f"nonlinear algebraic {'loop' if len(block) > 1 else 'equation'} in "
                 f"{names}: {eqs_text(block)}; only blocks linear in their unknowns are "
                 f"solved")
        if len(block) == 1:
            sol = -g0 / jac
        else:
            sol = ca.solve(jac, -g0)
        for i, v in enumerate(vars_):
            solved[unknown_syms[v].name()] = sol[i]
    return solved
