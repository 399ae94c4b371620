"""Re-solving after a change of solver, mode or settings (pure: no GL): the undo step it
leaves only if the re-solve moves the pose. Used by :mod:`ikpose.app.commands` and
:mod:`ikpose.app.posing_commands`."""

from __future__ import annotations

from dataclasses import replace

from ikpose.app.state import AppState

RESOLVE_LABEL = "solver change"


def push_resolve(state: AppState) -> None:
    """Before a change of solver, mode or settings that re-solves the goals: remember the
    state; :func:`ikpose.app.solving.advance` makes it one undo step if the re-solve moves
    the pose (a run of changes, a slider drag or Tab Tab Tab, shares it; a change that
    moves nothing leaves no empty undo step)."""
    if state.goals and state.drag is None and state.resolve_before is None:
        state.resolve_before = state.snapshot(RESOLVE_LABEL)


def resolve(state: AppState) -> None:
    """After a solver / mode / settings change: solve the goals again from the current pose."""
    if state.drag is None:
        state.solve_start = state.pose.copy()
    state.solver_state = None
    state.solve_pending = bool(state.goals)
    state.touch()


def set_settings(state: AppState, **changes) -> None:
    """Change solver settings (IKSettings fields); invalid values raise IkposeError."""
    new = replace(state.settings, **changes).validated()
    if new == state.settings:
        return
    push_resolve(state)
    state.settings = new
    resolve(state)
