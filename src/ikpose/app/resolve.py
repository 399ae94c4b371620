"""Re-solving after a change of solver, mode or settings (pure: no GL): the undo step it
leaves only if the re-solve moves the pose. Used by :mod:`ikpose.app.commands` and
:mod:`ikpose.app.posing_commands`."""

from __future__ import annotations

from dataclasses import replace

from ikpose.app.state import AppState

RESOLVE_LABEL = "solver change"


def push_resolve(state: AppState) -> None:
    """Before a change of solver, mode or settings that re-solves the handles: remember the
    state; :func:`ikpose.app.solving.advance` makes it one undo step if the re-solve moves
    the pose (a run of changes, a slider drag or Tab Tab Tab, shares it; a change that
    moves nothing leaves no empty undo step). While a widget is held (:func:`hold_widget`)
    the state from its grab is the one step of the whole drag."""
    if not state.handles or state.drag is not None or state.resolve_before is not None:
        return
    if not state.held:
        state.resolve_before = state.snapshot(RESOLVE_LABEL)
    elif not state.held_pushed:
        if state.held_before is None:
            state.held_before = state.snapshot(RESOLVE_LABEL)
        state.resolve_before = state.held_before


def hold_widget(state: AppState, held: bool) -> None:
    """Whether a widget (a slider) is held this frame: from its grab to its release every
    change it makes shares one undo step (the GUI calls this once a frame)."""
    if held and not state.held:
        state.held_before = state.resolve_before  # a change in the grab's own frame came first
        state.held_pushed = False
    elif not held:
        state.held_before, state.held_pushed = None, False
    state.held = bool(held)


def took_resolve_step(state: AppState) -> None:
    """The pending re-solve step was pushed: a held widget makes no other."""
    state.resolve_before = None
    if state.held:
        state.held_pushed = True


def resolve(state: AppState) -> None:
    """After a solver / mode / settings change: solve the handles again from the current pose."""
    if state.drag is None:
        state.solve_start = state.pose.copy()
    state.solver_state = None
    state.solve_pending = bool(state.handles)
    state.touch()


def set_settings(state: AppState, **changes) -> None:
    """Change solver settings (IKSettings fields); invalid values raise IkposeError."""
    new = replace(state.settings, **changes).validated()
    if new == state.settings:
        return
    push_resolve(state)
    state.settings = new
    resolve(state)
