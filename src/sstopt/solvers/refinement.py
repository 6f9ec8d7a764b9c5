"""One mesh level of a direct solve, assessed: error estimate, switches, certificate, next mesh.

:func:`assess` gathers, for a solved Radau NLP, everything the direct
solver's refinement loop and its verdict need: the estimated discretisation
error of every interval (:func:`sstopt.solvers.mesh.interval_errors`), the
switching times of the control (from the switching function, see
:func:`sstopt.solvers.mesh.switch_times`), the minimum-principle certificate
(:func:`sstopt.solvers.certificate.certify`) and the mesh to solve next
(:func:`sstopt.solvers.mesh.refine_mesh`), with the singular arcs of the control
smoothed on it (:mod:`sstopt.solvers.singular_mesh`).  :func:`arc_control` turns the
switches into the control that re-simulation flies (bounds held across the switches).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from . import singular_mesh
from .arcs import ArcControl, control_arcs
from .certificate import (
    CertificateOptions,
    NodeData,
    certify,
    hamiltonian_scale,
    linear_controls,
    node_data,
    switching_function,
)
from .collocation import NLPResult, Transcription
from .mesh import MeshError, RefinementOptions, interval_errors, refine_mesh, switch_times
from .radau import RadauMesh


@dataclass
class Assessment:
    """What :func:`assess` found on one solved mesh.

    Attributes
    ----------
    tr : Transcription
        The transcription on the mesh as solved (free knots in place).
    error : MeshError
        Interval errors.
    switches : list of float
        Switching and junction times, s.
    nodes : NodeData
        The certificate's inputs (costates from the multipliers, ...).
    next_mesh : RadauMesh or None
        The mesh to solve next (None: the node guard stops refinement).
    certificate_options : CertificateOptions or None
        Thresholds of the certificate (:attr:`certificate`, computed on demand:
        only the last mesh's is needed).
    singular : list of tuple
        The singular arcs found (:func:`sstopt.solvers.singular_mesh.detect`), which the
        next mesh smooths.
    """

    tr: Transcription
    error: MeshError
    switches: list[float]
    nodes: NodeData
    next_mesh: RadauMesh | None
    certificate_options: CertificateOptions | None = None
    singular: list[tuple] = field(default_factory=list)
    _certificate: dict[str, Any] | None = None

    @property
    def certificate(self) -> dict[str, Any]:
        """:func:`~sstopt.solvers.certificate.certify`'s figures (computed when first read)."""
        if self._certificate is None:
            self._certificate = certify(self.tr.problem, self.nodes, self.certificate_options)
        return self._certificate

    def converged(self, tol: float) -> bool:
        """True when every interval's estimated error is at most ``tol``.

        A switch inside an interval (no knot on it) shows as a large error
        there, since no polynomial follows a jump; so this also says the
        switches sit on knots.
        """
        return self.error.worst <= tol


def assess(tr: Transcription, res: NLPResult, refinement: RefinementOptions,
           certificate: CertificateOptions | None = None, *,
           smooth_singular: bool = False) -> Assessment:
    """Assess a solved level (see the module docstring).

    ``tr`` may have free knots; the assessment is made on the mesh as solved.  With
    ``smooth_singular`` (the one-phase direct solver, whose NLP has the penalty), the
    singular arcs found (:func:`singular_arcs_of`) replace the switches inside them by
    their junctions, and the next mesh smooths the control on them
    (:mod:`sstopt.solvers.singular_mesh`).
    """
    tr = tr.solved(res.w)
    pr = tr.problem
    nodes = node_data(tr, res)
    err = interval_errors(tr, res.w)
    sigma = switching_function(pr, nodes)
    tf = nodes.tf
    knots = tr.mesh.breakpoints * tf
    sw = switch_times(nodes.t, nodes.u, pr.u_lower, pr.u_upper, sigma, knots=knots)
    arcs = singular_arcs_of(pr, nodes, sigma, knots) if smooth_singular else []
    if arcs:
        # the arc's junctions are its switches; the chatter inside it is none
        sw = [t for t in singular_mesh.without(sw, arcs) if 0.0 < t < tf]
    nxt = refine_mesh(tr.mesh, err.errors, refinement, [s / tf for s in sw])
    if nxt is not None and arcs:
        nxt = singular_mesh.mark(nxt, [(i, a / tf, b / tf) for i, a, b, *_ in arcs],
                                 singular_mesh.next_weight(tr.mesh, res.penalty,
                                                           refinement.objective_tol))
    return Assessment(tr, err, sw, nodes, nxt, certificate, arcs)


def singular_arcs_of(pr, nodes: NodeData, sigma, knots) -> list[tuple]:
    """The singular arcs of a level (:func:`sstopt.solvers.singular_mesh.detect`)."""
    if not pr.n_u:
        return []
    lin = linear_controls(pr)
    if not lin:
        return []
    return singular_mesh.detect(nodes.t, nodes.u, sigma, hamiltonian_scale(pr, nodes),
                                pr.u_lower, pr.u_upper, lin, knots)


def arc_control(base, a: Assessment) -> ArcControl:
    """The control of a solved level with its bound arcs held across the switches (for
    re-simulation: :meth:`sstopt.solvers.arcs.ArcControl.build`)."""
    pr = a.tr.problem
    arcs = control_arcs(a.nodes.t, a.nodes.u, pr.u_lower, pr.u_upper, a.switches, a.nodes.tf)
    return ArcControl.build(base, arcs, pr.u_lower, pr.u_upper, tf=a.nodes.tf)


__all__ = ["Assessment", "arc_control", "assess"]
