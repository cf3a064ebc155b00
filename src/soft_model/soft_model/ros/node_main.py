"""The shared ``main()`` of the stack's nodes: :func:`run_node`.

Every node executable (``plant``, ``model_monitor``, ``pressure_regulators``, ``imu``,
``estimator``, ``pbac``) runs the same life cycle, written once here:

1. ``-h`` / ``--help`` prints the usage (with the parameter table of
   :func:`soft_model.ros.params.describe`) and returns 0 **before** ``rclpy`` is imported or
   initialised (no DDS participant, no log file);
2. ``rclpy.init()``; the node is constructed by ``factory()``; exceptions listed in ``errors``
   (bad parameters, hardware that cannot be opened, ...) become one line on stderr,
   ``"<name>: <prefix><exception>"``, and an exit status;
3. spin (``rclpy.spin``, on an executor made by ``executor()`` if given, or a custom ``spin``);
4. ``KeyboardInterrupt`` (SIGINT) and ``ExternalShutdownException`` (SIGTERM) are a clean stop
   (status 0); with ``tolerate_shutdown_race`` any other exception raised while the context is
   already shut down (a callback that published on the invalid context) is a clean stop too;
5. ``finally`` -- also on a signal or an exception -- ``cleanup(node)`` (the node's safe outputs,
   e.g. the regulators venting to 0 Pa), ``node.destroy_node()``, ``rclpy.try_shutdown()``.

The module imports no ROS package at import time, so a node's ``--help`` stays fast.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from soft_model.ros.params import wants_help

NodeT = TypeVar("NodeT")


@dataclass(frozen=True)
class ExitOn:
    """Exceptions of ``types`` end the node with one stderr line and exit status ``status``.

    The line is ``f"{name}: {prefix}{exc}"``. By default only exceptions raised while the node
    is constructed are mapped; with ``during_spin`` also those raised while it spins.
    """

    types: tuple[type[BaseException], ...]
    status: int
    prefix: str = ""
    during_spin: bool = False


def set_realtime(logger: Any, priority: int) -> bool:
    """Run the calling thread with SCHED_FIFO at ``priority`` (1-99; 0: leave it). Call it from the
    executor's thread before spinning; threads started earlier (DDS) keep their policy. Logs the
    outcome (a warning if not permitted) and returns whether it took effect."""
    if priority <= 0:
        return False
    import os

    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
    except (OSError, AttributeError) as exc:
        logger.warning(f"rt_priority {priority}: not permitted ({exc}); normal priority")
        return False
    logger.info(f"SCHED_FIFO priority {priority}")
    return True


#: A bad parameter or configuration file (``ParameterError`` is a ``ValueError``): exit 2.
BAD_PARAMETERS = ExitOn((ValueError,), 2)
#: A bus or port that cannot be opened: exit 1.
NO_HARDWARE = ExitOn((OSError,), 1, "cannot open the hardware: ")
#: The simulation nodes: a bad parameter, an unreadable model file or a diverging simulation,
#: at start or while spinning: exit 2.
MODEL_ERRORS = ExitOn((ValueError, OSError, FloatingPointError), 2, during_spin=True)


def _help_anywhere(argv: Sequence[str]) -> bool:
    return "-h" in argv or "--help" in argv


def run_node(
    name: str,
    factory: Callable[[], NodeT],
    usage: str | Callable[[], str],
    argv: Sequence[str] | None = None,
    cleanup: Callable[[NodeT], None] | None = None,
    executor: Callable[[], Any] | None = None,
    *,
    spin: Callable[[NodeT], None] | None = None,
    errors: Sequence[ExitOn] = (BAD_PARAMETERS, NO_HARDWARE),
    tolerate_shutdown_race: bool = True,
    help_anywhere: bool = False,
    prog: str | None = None,
) -> int:
    """Run one node from the command line and return its exit status.

    Args:
        name: the executable's name, the prefix of the one-line error messages.
        factory: makes the node (called after ``rclpy.init()``); it reads its parameters.
        usage: the ``--help`` text (printed as is), or a function returning it (called only
            for ``--help``).
        argv: the arguments after the program name (default ``sys.argv[1:]``), node
            arguments first, then ``--ros-args ...``.
        cleanup: called with the node in ``finally`` (signal, exception or normal end) before
            ``destroy_node()``, e.g. to vent the regulators; not called if construction failed.
        executor: makes the executor to spin on (e.g. ``MultiThreadedExecutor``), after
            ``rclpy.init()``; it is shut down in ``finally``. Default: rclpy's global executor.
        spin: a custom spin loop ``spin(node)`` instead of ``rclpy.spin`` (e.g. the plant's
            fast mode); ``executor`` is then not used.
        errors: exception -> (message prefix, status) rules, the first matching one applies
            (see :class:`ExitOn`). Default: ``ValueError`` -> 2, ``OSError`` -> 1 (both at
            construction).
        tolerate_shutdown_race: an unmapped exception raised while ``rclpy.ok()`` is False is a
            clean stop (status 0) instead of being re-raised.
        help_anywhere: ``-h`` / ``--help`` anywhere in ``argv`` asks for help (default: only
            before ``--ros-args``, :func:`soft_model.ros.params.wants_help`).
        prog: program name given to ``rclpy.init`` (default ``sys.argv[0]``).

    Returns:
        0 on ``--help`` or a clean stop, else the status of the matching :class:`ExitOn` rule.
        Other exceptions propagate (after the cleanup).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if _help_anywhere(args) if help_anywhere else wants_help(args):
        print(usage() if callable(usage) else usage)
        return 0
    import rclpy
    from rclpy.executors import ExternalShutdownException

    start_types = tuple(t for rule in errors for t in rule.types)
    spin_types = tuple(t for rule in errors if rule.during_spin for t in rule.types)

    def fail(exc: BaseException, during_spin: bool) -> int:
        for rule in errors:
            if isinstance(exc, rule.types) and (rule.during_spin or not during_spin):
                print(f"{name}: {rule.prefix}{exc}", file=sys.stderr)
                return rule.status
        raise exc  # pragma: no cover - the except clauses only catch mapped types

    rclpy.init(args=[sys.argv[0] if prog is None else prog, *args])
    node: NodeT | None = None
    ex: Any = None
    try:
        try:
            node = factory()
        except start_types as exc:
            return fail(exc, during_spin=False)
        if spin is not None:
            spin(node)
        else:
            ex = executor() if executor is not None else None
            rclpy.spin(node, executor=ex)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except spin_types as exc:
        return fail(exc, during_spin=True)
    except Exception:
        if not tolerate_shutdown_race or rclpy.ok():
            raise
        # else a callback raced with the signal-triggered shutdown (e.g. publish on the invalid context)
    finally:
        if node is not None:
            if cleanup is not None:
                cleanup(node)
            if ex is not None:
                ex.shutdown()
            node.destroy_node()  # type: ignore[attr-defined]
        rclpy.try_shutdown()
    return 0
