"""The shooting Jacobian: the residual function's forward derivative in one sweep."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

__all__ = ["forward_jacobian", "jacobian_function"]


def forward_jacobian(r_fn: ca.Function, inputs: Sequence[ca.MX], r: ca.MX, multiple: int = 1
                     ) -> tuple[ca.MX, ca.MX]:
    """``dr/dz`` and ``dr/dL`` of a shooter's residual function ``r_fn`` in one forward sweep.

    Parameters
    ----------
    r_fn : casadi.Function
        The residuals (inputs ``z``, then :data:`.shooter.INPUT_NAMES`, ``L`` among them).
    inputs : sequence of casadi.MX
        Where: ``r_fn``'s inputs.
    r : casadi.MX
        ``r_fn``'s value there.
    multiple : int, optional
        Zero directions are added up to a multiple of this (the directions that the
        derivative of a compiled kernel is asked for at a time: :mod:`.shooter`).

    Returns
    -------
    (casadi.MX, casadi.MX)
        The forward derivative in ``n_z + 1`` directions, the columns of the identity in
        ``z`` and then ``L``: the same numbers as ``ca.jacobian`` of the graph, and
        cheaper in CasADi's virtual machine (README, Performance).
    """
    nz = inputs[0].numel()
    nd = nz + 1 + (-(nz + 1) % multiple)
    seeds = [ca.DM.zeros(v.size1(), v.size2() * nd) for v in inputs]
    seeds[0] = ca.horzcat(ca.DM.eye(nz), ca.DM.zeros(nz, nd - nz))
    seeds[r_fn.index_in("L")] = ca.horzcat(ca.DM.zeros(1, nz), ca.DM.ones(1, 1),
                                           ca.DM.zeros(1, nd - nz - 1))
    sens = r_fn.forward(nd)(*inputs, r, *seeds)
    return sens[:, :nz], sens[:, nz]


def jacobian_function(r_fn: ca.Function) -> ca.Function:
    """The function ``shoot_rJ`` (residuals, ``dr/dz``, ``dr/dL``) of a shooter's ``r``:
    what :mod:`.native` compiles a queued Jacobian from (the job holds ``r`` only)."""
    inputs = r_fn.mx_in()
    r = r_fn(*inputs)
    return ca.Function("shoot_rJ", inputs, [r, *forward_jacobian(r_fn, inputs, r)],
                       r_fn.name_in(), ["r", "J", "J_L"])
