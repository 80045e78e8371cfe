"""A sphinx-gallery image scraper for the Figures hopperflow returns.

hopperflow's plotting functions build :class:`matplotlib.figure.Figure` objects without
pyplot (a library should not open windows or keep global figure state), so the default
scraper, which asks pyplot for its figures, would miss them. This one saves every live
Figure a code block made — pyplot's and hopperflow's — in the order they were created,
then closes pyplot's.
"""

from __future__ import annotations

import gc
import itertools
import weakref
from pathlib import PurePosixPath

_seen: weakref.WeakSet = weakref.WeakSet()
_order = itertools.count()
_born: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def figures(block, block_vars, gallery_conf, **kwargs) -> str:
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure
    from sphinx_gallery.scrapers import figure_rst

    live = [o for o in gc.get_objects() if isinstance(o, Figure) and o not in _seen]
    for fig in live:
        _born.setdefault(fig, next(_order))
    paths = []
    # the path iterator yields as many names as asked for
    names = block_vars["image_path_iterator"]
    for fig, path in zip(sorted(live, key=_born.get), names, strict=False):
        path = PurePosixPath(path)
        fig.savefig(path, **kwargs)
        _seen.add(fig)
        paths.append(path)
    plt.close("all")
    return figure_rst(paths, gallery_conf["src_dir"])
