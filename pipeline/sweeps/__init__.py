"""Monte Carlo validation of controller gains: gains files (:mod:`.gains`), the process-pool
and Dask runner (:mod:`.runner`), the pass/fail verdict (:mod:`.verdict`) and replay files
of single runs (:mod:`.replay`)."""
