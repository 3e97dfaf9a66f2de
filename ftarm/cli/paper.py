"""``ftarm paper`` and ``ftarm design``: the seed paper's examples and the Givens designs."""

from __future__ import annotations

import click

from ftarm.cli.options import CONTEXT, emit_json
from ftarm.defaults import DEFAULT_MAX_JOINTS
from ftarm.io.report import format_table


@click.command("paper", context_settings=CONTEXT)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of tables.")
@click.option(
    "--max-n",
    default=8,
    show_default=True,
    type=click.IntRange(2, 100),
    help="Largest number of joints n in the table of the bound.",
)
def paper_cmd(as_json: bool, max_n: int) -> None:
    """Reproduce every worked example of the seed paper's Section IV, and its errata.

    For each example: m, n, the worst-case dexterity the paper states, the value computed
    for each locked joint from the corrected matrix, the orthogonality error, and beside it
    a Givens design of the same size and the ideal bound sqrt((n - m) / n).
    """
    from ftarm.designs import paper

    examples = paper.examples()
    errata = paper.errata()
    table = paper.bound_table(max_n)
    ok = all(e.ok for e in examples) and all(e["holds"] for e in errata)
    if as_json:
        emit_json(
            {
                "examples": [e.to_dict() for e in examples],
                "errata": errata,
                "bound": table,
                "ok": ok,
            }
        )
    else:
        click.echo("Section IV examples (values unitless; J has unit singular values)\n")
        rows = [
            [
                e.equation,
                e.m,
                e.n,
                e.stated,
                " ".join(f"{v:.12f}" for v in e.computed),
                e.orthogonality_error,
                e.givens_worst_case,
                e.ideal,
                "pass" if e.ok else "FAIL",
            ]
            for e in examples
        ]
        head = ["eq.", "m", "n", "stated", "computed f=1..n", "orth. err", "Givens", "ideal", ""]
        click.echo(format_table(head, rows))
        click.echo("\nErrata (printed equation -> corrected form, checked numerically)\n")
        for e in errata:
            mark = "confirmed" if e["holds"] else "NOT CONFIRMED"
            click.echo(f"  eq. {e['equation']}: {e['printed']}")
            click.echo(f"      -> {e['corrected']}")
            if e["printed_value"] is not None:
                click.echo(
                    f"      {e['check']}: printed {e['printed_value']:.3e}, "
                    f"corrected {e['corrected_value']:.3e} ({mark})"
                )
            else:
                click.echo(f"      {e['check']} ({mark})")
        click.echo("\nBound sqrt((n - m) / n) against Givens designs (seed 0)\n")
        click.echo(
            format_table(
                ["m", "n", "ideal", "Givens worst case", "sweeps"],
                [[r["m"], r["n"], r["ideal"], r["givens_worst_case"], r["sweeps"]] for r in table],
            )
        )
        click.echo(f"\n{'all checks pass' if ok else 'SOME CHECKS FAIL'}")
    if not ok:
        raise click.exceptions.Exit(1)


@click.command("design", context_settings=CONTEXT)
@click.argument("m", type=int)
@click.argument("n", type=int)
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Seed of the random start.",
)
@click.option(
    "--failures",
    default=1,
    show_default=True,
    type=int,
    help="Joints locked at once: 2 searches the best two-failure design (an equiangular tight "
    "frame where one exists) and compares it with the Givens design; 3 or more measures the "
    "Givens design.",
)
@click.option(
    "--starts",
    default=24,
    show_default=True,
    type=click.IntRange(1, 10_000),
    help="Starts of the two-failure max-min search (--failures 2).",
)
@click.option(
    "--tol",
    default=1e-14,
    show_default=True,
    type=float,
    help="Squared column norms equal within this are not rotated (unitless).",
)
@click.option("--max-sweeps", default=100, show_default=True, type=int, help="Give up after this.")
@click.option(
    "--max-joints",
    default=DEFAULT_MAX_JOINTS,
    show_default=True,
    type=click.IntRange(min=2),
    help="Refuse designs of more joints (an N x N matrix, about N^3 work per sweep).",
)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of tables.")
def design_cmd(
    m: int,
    n: int,
    seed: int,
    failures: int,
    starts: int,
    tol: float,
    max_sweeps: int,
    max_joints: int,
    as_json: bool,
) -> None:
    """Build an ideal fault-tolerant M x N Jacobian with the Givens sweep algorithm.

    M is the task-space dimension and N the number of joints (1 <= M < N). Prints V^T, the
    Jacobian (its top M rows), the per-joint locked dexterity and the sweep history. With
    --failures 2: the best design for any two joints locked at once, beside the Givens
    design's two-failure value and the bound of docs/theory.md.
    """
    import numpy as np

    from ftarm.designs.givens import givens_design
    from ftarm.measures.locked import fault_tolerance

    if not (tol > 0 and np.isfinite(tol)):  # checked whatever --failures (never ignored)
        raise click.BadParameter(f"tol must be a positive number, got {tol}", param_hint="--tol")
    if max_sweeps < 1:
        raise click.BadParameter(
            f"max_sweeps must be at least 1, got {max_sweeps}", param_hint="--max-sweeps"
        )
    if failures == 2:
        _two_failure_design(m, n, seed, starts, as_json)
        return

    design = givens_design(m, n, seed=seed, tol=tol, max_sweeps=max_sweeps, max_joints=max_joints)
    ft = fault_tolerance(design.jacobian, failures)
    if as_json:
        emit_json({**design.to_dict(), **ft.to_dict(), "seed": seed})
        return
    click.echo(
        f"Givens design, m = {m}, n = {n}, seed {seed}: {design.sweeps} sweeps, "
        f"{design.rotations} rotations, orthogonality error "
        f"{design.orthogonality_error:.1e}\n"
    )
    vt = np.array2string(design.vt, precision=6, suppress_small=True, max_line_width=160)
    click.echo(f"V^T (top {m} rows = J):\n{vt}\n")
    labels = [", ".join(str(j + 1) for j in s) for s in ft.subsets]
    rows = [[lab, v] for lab, v in zip(labels, ft.locked_sigma_min, strict=True)]
    click.echo(format_table([f"locked joint{'s' if failures > 1 else ''}", "f_sigma_m"], rows))
    click.echo(
        f"\nworst case {float(ft.worst_case):.12f}, ideal {ft.ideal:.12f}, "
        f"efficiency {float(ft.efficiency):.12f}"
    )
    click.echo("spread of R_i after each sweep: " + " ".join(f"{s:.1e}" for s in design.spread))


def _two_failure_design(m: int, n: int, seed: int, starts: int, as_json: bool) -> None:
    import numpy as np

    from ftarm.designs.two_failures import two_failure_design
    from ftarm.measures.locked import fault_tolerance

    design = two_failure_design(m, n, starts=starts, seed=seed)
    ft = fault_tolerance(design.jacobian, 2)
    if as_json:
        emit_json({**ft.to_dict(), **design.to_dict(), "failures": 2})
        return
    vt = np.array2string(design.vt, precision=6, suppress_small=True, max_line_width=160)
    click.echo(f"Two-failure design, m = {m}, n = {n}, seed {seed}: {design.source}\n")
    click.echo(f"V^T (top {m} rows = J, J J^T = I):\n{vt}\n")
    labels = [f"{f + 1}, {g + 1}" for f, g in ft.subsets]
    rows = [[lab, v] for lab, v in zip(labels, ft.locked_sigma_min, strict=True)]
    click.echo(format_table(["locked joints", "f_sigma_m"], rows))
    click.echo(
        f"\nworst case over pairs {design.value:.6f}; the single-failure Givens design (seed "
        f"{seed}) keeps {design.givens_value:.6f}"
    )
    click.echo(
        f"bound (docs/theory.md, reached by equiangular tight frames) {design.bound:.6f}; "
        f"general k-failure bound {design.weak_bound:.6f}"
    )
    if design.starts:
        values = " ".join(f"{v:.6f}" for v in design.start_values[:8])
        click.echo(f"{design.starts} starts, best first: {values}")
