"""Matplotlib for files, not screens: every figure the package draws goes through
here, so none of them needs a display (CI, a server, a container)."""


def pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend (imported on first use:
    matplotlib is slow to import and most commands draw nothing)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
