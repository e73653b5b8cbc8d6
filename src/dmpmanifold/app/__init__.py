"""``dmpmanifold app``: the interactive planner in the browser (a top layer, beside the command line).

:mod:`.planning` is the logic behind the page as plain functions (no web framework: a loaded
model and a target in, a plan record or a refusal record out, plus the data the figures
draw); :mod:`.figures` turns those records into Plotly figures; :mod:`.page` is the Streamlit
script that lays them out; :mod:`.server` starts Streamlit on a host and port with the models
already loaded. Only :mod:`.page` and :mod:`.server` import Streamlit (the ``app`` extra).
"""
