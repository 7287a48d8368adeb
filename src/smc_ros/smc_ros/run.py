"""Running an rclpy node as an executable: init, fastest executor, clean shutdown.

SIGINT and SIGTERM both end the spin cleanly (rclpy's signal handlers), after which the node
gets a chance to publish a last safe command through ``on_shutdown``.
"""

from __future__ import annotations

import atexit
import contextlib
import signal
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from smc_ros.node_params import unknown_overrides

#: ``MM_SMC_EXECUTOR=single`` forces rclpy's SingleThreadedExecutor.
EXECUTOR_ENV = "MM_SMC_EXECUTOR"


def destroyed_on_failure(init: Callable[..., None]) -> Callable[..., None]:
    """For a node's ``__init__``: should it raise (an invalid parameter, a robot that does
    not build), the parts made so far are destroyed before the exception goes on. Left to the
    garbage collector, a half-built node is destroyed at some later moment, after its
    context may be shut down, and Fast DDS's participant teardown can then wait forever for
    its listener (seen once: a test process spinning in ``DomainParticipant::set_listener``)."""
    import functools

    @functools.wraps(init)
    def wrapper(self, *args: Any, **kwargs: Any) -> None:
        try:
            init(self, *args, **kwargs)
        except BaseException:
            try:
                Node.destroy_node(self)
            except Exception:   # the rcl node itself was never made: nothing to destroy
                pass
            raise
    return wrapper


def make_executor(context=None):
    """The fastest executor the installed rclpy has (for ``context``, default the global one):
    ``rclpy.experimental.EventsExecutor`` (rclpy >= 7.1, Jazzy), else the
    SingleThreadedExecutor.

    Every loop of the suite calls ``spin_once(timeout)`` and checks a :class:`StopFlag`
    between calls: the EventsExecutor's ``spin()`` (rclpy 7.1) busy-loops and ignores
    SIGINT/SIGTERM, its ``spin_once`` does neither. The SingleThreadedExecutor rebuilds its
    wait set on every call; ``make bench`` prints what a message in and out of a node costs
    with each.
    """
    import os

    if os.environ.get(EXECUTOR_ENV, "events") != "single":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except ImportError:
            pass
    return SingleThreadedExecutor(context=context)


class StopFlag:
    """SIGINT/SIGTERM set a flag instead of raising in the middle of a callback (rclpy's own
    handler turns SIGINT into KeyboardInterrupt at an arbitrary point, e.g. between a publish
    and its bookkeeping). Spin loops poll :attr:`requested`."""

    #: A signal this long after the first one means the graceful stop is stuck: the process
    #: then ends with the signal's default action (as a supervisor escalating SIGINT ->
    #: SIGTERM expects). Repeats within this time are part of the same stop.
    FORCE_AFTER = 2.0

    def __init__(self) -> None:
        self.requested = False
        self._first: float | None = None
        signal.signal(signal.SIGINT, self._set)
        signal.signal(signal.SIGTERM, self._set)
        atexit.register(self.finish)   # atexit runs before Python drops the signal handlers

    def _set(self, signum, frame) -> None:
        import os
        import time

        now = time.monotonic()
        if self._first is not None and now - self._first > self.FORCE_AFTER:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        if self._first is None:
            self._first = now
        self.requested = True

    def finish(self) -> None:
        """The graceful stop is done: ignore SIGINT from here on (registered for the
        interpreter's exit, so every process with a StopFlag gets it). Python's exit puts
        back the default actions before it tears down the modules (DDS, PyBullet: tens of ms),
        so a repeated SIGINT then (a second Ctrl-C, a supervisor repeating its stop request)
        would kill a process that stopped cleanly, with -2 instead of its exit code. SIGTERM
        keeps its default action: a supervisor's escalation still ends a stuck exit."""
        signal.signal(signal.SIGINT, signal.SIG_IGN)


#: Seconds the middleware's teardown (executor, node, context; the node's publishers flushed
#: first, at most ``FLUSH_TIMEOUT``) may take before the process ends anyway.
TEARDOWN_LIMIT = 6.0


@contextlib.contextmanager
def teardown_limit(seconds: float = TEARDOWN_LIMIT):
    """Bounds the teardown: past ``seconds`` the Python stacks of every thread go to stderr
    and the process exits with 1 (``faulthandler``: its own thread, so it fires even when
    the teardown is stuck in native code holding the GIL, where a signal handler never runs).
    Seen about once in 40 demo runs on this VM: an arm controller whose node destruction
    spun in the middleware after the simulator had exited, until the demo killed it. A
    supervisor then sees a failure with its traceback, not a process it must kill."""
    import faulthandler

    faulthandler.dump_traceback_later(seconds, exit=True, file=sys.stderr)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


def init_ros(argv: list[str] | None = None) -> StopFlag:
    """``rclpy.init`` without rclpy's signal handlers, plus a :class:`StopFlag`."""
    rclpy.init(args=sys.argv if argv is None else argv,
               signal_handler_options=SignalHandlerOptions.NO)
    return StopFlag()


class ContextWatch:
    """``rclpy.ok()`` asked at most every ``period`` seconds: it takes a lock and calls into
    rcl (a few us), which a loop asking between any two messages pays at every step."""

    def __init__(self, period: float = 0.01, context=None) -> None:
        self.period, self._context = period, context
        self._ok, self._next = True, 0.0

    def ok(self) -> bool:
        now = time.monotonic()
        if now >= self._next:
            self._ok = rclpy.ok(context=self._context)
            self._next = now + self.period
        return self._ok


def spin_until_stopped(executor, stop: StopFlag, period: float = 0.1) -> None:
    context = ContextWatch()
    while not stop.requested and context.ok():
        executor.spin_once(timeout_sec=period)


def params_files(argv: Sequence[str]) -> list[str]:
    """The ``--params-file`` paths among the ``--ros-args`` of ``argv``."""
    return [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--params-file"]


def check_params_files(argv: Sequence[str]) -> str | None:
    """Why a ``--params-file`` of ``argv`` cannot be used (missing, unreadable, not a YAML
    map), or ``None``: said in one line before rclpy reports it with a traceback."""
    import yaml

    for path in params_files(argv):
        try:
            with open(path) as fh:
                data = yaml.safe_load(fh)
        except OSError as exc:
            return f"--params-file {path}: {exc.strerror or exc}"
        except yaml.YAMLError as exc:
            return f"--params-file {path}: not valid YAML ({str(exc).splitlines()[0]})"
        if not isinstance(data, dict):
            return f"--params-file {path}: expected a map of node names, got {type(data).__name__}"
    return None


def params_file_warnings(node: Node, argv: Sequence[str]) -> list[str]:
    """A line for each ``--params-file`` with no section for this node (a misspelt node name:
    every parameter in it would be silently ignored), naming the nearest section."""
    import difflib
    import fnmatch

    import yaml

    names = {node.get_name(), node.get_fully_qualified_name(),
             node.get_fully_qualified_name().lstrip("/")}
    lines = []
    for path in params_files(argv):
        with open(path) as fh:
            sections = [str(k) for k in (yaml.safe_load(fh) or {})]
        if any(k in names or ("*" in k and any(fnmatch.fnmatch(n, k.replace("**", "*"))
                                               for n in names)) for k in sections):
            continue
        near = difflib.get_close_matches(node.get_name(), [k.lstrip("/") for k in sections],
                                         n=1, cutoff=0.5)
        # The file's section is the misspelt name: say which section to rename, to what.
        hint = (f"; rename its section '{near[0]}' to '{node.get_name()}'" if near
                else f"; name its section '{node.get_name()}' (or /**)")
        lines.append(f"--params-file {path} has no section for node '{node.get_name()}' "
                     f"(sections: {', '.join(sections) or 'none'}): its parameters are "
                     f"ignored{hint}")
    return lines


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}"


def run_node(factory: Callable[[], Node], argv: list[str] | None = None,
             executor_factory: Callable[[], object] = make_executor,
             spin: Callable[[Node, object, StopFlag], int] | None = None) -> int:
    """Create the node with ``factory`` and spin it until SIGINT/SIGTERM; returns an exit code.

    ``spin(node, executor, stop)`` replaces the default loop (the simulator drives its own);
    its return value is the exit code. On the way out the node may publish a last safe command
    (``on_shutdown``). Bad start-up input gets one line on stderr and exit code 2: a missing
    or unreadable ``--params-file``, arguments rclpy cannot parse, an invalid parameter
    (``ValueError`` from the factory). Unknown parameters get a warning each.
    """
    args = list(sys.argv if argv is None else argv)
    err = check_params_files(args)
    if err:
        print(f"[FATAL] {err}", file=sys.stderr)
        return 2
    try:
        stop = init_ros(args)
    except Exception as exc:   # rcl's argument parser: RCLError, with a long context dump
        print(f"[FATAL] cannot start ROS with these arguments: {_one_line(exc)}",
              file=sys.stderr)
        return 2
    node = None
    executor = None
    code = 0
    try:
        node = factory()
        for line in unknown_overrides(node) + params_file_warnings(node, args):
            node.get_logger().warning(line)
        executor = executor_factory()
        executor.add_node(node)
        if spin is None:
            spin_until_stopped(executor, stop)
        else:
            code = spin(node, executor, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as exc:
        print(f"[FATAL] {exc}", file=sys.stderr)
        code = 2
    except RCLError as exc:   # e.g. a params file rcl cannot load for this node
        print(f"[FATAL] {_one_line(exc)}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            on_shutdown = getattr(node, "on_shutdown", None)
            if on_shutdown is not None and rclpy.ok():
                on_shutdown()
        with teardown_limit():
            if node is not None:
                if executor is not None:
                    executor.shutdown(timeout_sec=1.0)   # before the node it serves goes away
                node.destroy_node()
            rclpy.try_shutdown()
    return code
