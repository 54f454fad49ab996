"""Output media every run kind shares: the rerun side (:mod:`kite_exudyn.output.rerun`: stream, recorder base, palette, view helpers)
and the matplotlib side (:mod:`kite_exudyn.output.plots`: fixed figure sizes, saving, grids, cycle colours). No run kind lives here.
"""
