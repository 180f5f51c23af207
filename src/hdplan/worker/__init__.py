"""A warm worker for the ``hdplan`` command: the libraries and kernels loaded once.

A command in a fresh process pays for loading numpy, MuJoCo, numba and hdplan's
compiled kernels (about a second here) before its work, which on the default scene
takes a tenth of that. ``hdplan worker start`` starts one process that loads them and
runs a default plan once, then waits on a Unix socket; each ``hdplan`` command run
from a shell afterwards (same Python, same hdplan files, same environment variables
that the libraries read when they load) hands its arguments, working folder,
environment and standard streams to the worker, which forks a copy of itself to run
the command there, and returns its exit status (:mod:`hdplan.worker.client`,
:mod:`hdplan.worker.server`). What the command prints and writes is what it would in
its own process.

Who can reach it: the socket lives in a folder only its user can open (0700, checked
at each use, never taken over when another user owns it or others may write it); the
worker also checks the connecting process's user (``SO_PEERCRED``). A Unix socket is
not reachable from another machine. The worker stops after an idle time (30 min by
default) or at ``hdplan worker stop``; once hdplan's files change, it serves no command
(their key is another) and waits out its idle time (``hdplan worker stop --all`` stops
it). ``HDPLAN_WORKER=0`` runs every command in its own process.
"""
