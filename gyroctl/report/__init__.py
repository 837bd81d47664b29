"""Writers: submodules imported on first use (``gyroctl.report.<module>``)."""

from .._lazy import submodule as _submodule


def __getattr__(name: str):
    return _submodule(__name__, name)
