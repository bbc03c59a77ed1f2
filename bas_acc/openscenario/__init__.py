"""OpenSCENARIO 1.x files: read (:mod:`.reader`), modelled (:mod:`.model`), run (:mod:`.world`).

The longitudinal subset of ASAM OpenSCENARIO that an ACC is tested on (UN R157 ALKS,
Euro NCAP car-to-car rear): the reader refuses everything else in one line naming the
element. Importing this package loads no XML library; :mod:`.reader` does.
"""

__all__: list[str] = []
