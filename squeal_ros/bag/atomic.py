"""Files that appear whole or not at all: written under a temporary name beside the target
and renamed onto it when complete; a failed or interrupted write leaves neither."""

from __future__ import annotations

import os
import signal
import tempfile
from contextlib import contextmanager
from pathlib import Path

from ..usage import OutputError

__all__ = ["AtomicFile", "apply_default_mode", "remove_pending", "signals_deferred"]

_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}
# Temporary files of this process not yet renamed or removed: what an interrupt must remove.
_PENDING: set[str] = set()


def apply_default_mode(path, directory: bool = False) -> None:
    """Give ``path`` the mode a new file (or directory) gets under the umask.

    mkstemp and mkdtemp, used for the temporary names, make them private (0600, 0700).
    """
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, (0o777 if directory else 0o666) & ~umask)


@contextmanager
def signals_deferred():
    """Hold SIGINT/SIGTERM until the block ends (a rename or a clean-up is never cut half-way)."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _remove(temporary: str) -> None:
    if os.path.exists(temporary):
        os.remove(temporary)
    _PENDING.discard(temporary)


def remove_pending() -> None:
    """Remove every temporary file of this process not yet committed or aborted: after an
    interrupt, including one that came before its owner could hold the :class:`AtomicFile`."""
    with signals_deferred():
        for temporary in list(_PENDING):
            _remove(temporary)


class AtomicFile:
    """``path`` written through :attr:`file` (text, or bytes when ``binary``), renamed onto
    ``path`` by :meth:`commit`; :meth:`abort` removes it.  ``what`` names the content in errors:
    an OSError while writing (a full disk) becomes an :class:`OutputError` naming the file and
    ``what``.

    As a context manager it commits on success and aborts on any exception.
    """

    def __init__(
        self, path: str | os.PathLike, what: str, *, binary: bool = False, fsync: bool = True
    ):
        self.path, self.what, self._fsync, self._done = Path(path), what, fsync, False
        with signals_deferred():  # a signal cannot leave a temporary file unregistered
            descriptor, self.temporary = tempfile.mkstemp(
                dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp"
            )
            _PENDING.add(self.temporary)
        self.file = (
            os.fdopen(descriptor, "wb")
            if binary
            else os.fdopen(descriptor, "w", encoding="utf-8", newline="")
        )

    def write(self, data) -> None:
        try:
            self.file.write(data)
        except OSError as error:
            raise self._error(error) from None

    def _error(self, error: OSError) -> OutputError:
        return OutputError(
            error.errno, f"cannot write {self.path} ({self.what}): {error.strerror or error}"
        )

    def commit(self) -> None:
        """Flush, sync and rename onto ``path``."""
        try:
            self.file.flush()
            if self._fsync:
                os.fsync(self.file.fileno())
            self.file.close()
            with signals_deferred():
                apply_default_mode(self.temporary)
                os.replace(self.temporary, self.path)
                _PENDING.discard(self.temporary)
                self._done = True
        except OSError as error:
            self.abort()
            raise self._error(error) from None
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Drop what was written; ``path`` is left untouched."""
        with signals_deferred():
            if self._done:
                return
            self._done = True
            try:
                self.file.close()
            except OSError:
                pass  # a full disk again: the file goes anyway
            finally:
                _remove(self.temporary)

    def __enter__(self) -> AtomicFile:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.abort()
