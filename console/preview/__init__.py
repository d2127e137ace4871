"""The viser 3D preview of a trajectory: its own process, one scene per browser.

``python -m console.preview --data-dir DIR`` runs a viser server bound to loopback (its port
in ``DIR/preview/address.json``); the API proxies the browser to it after checking the login
and the patient (``server/api/routes/preview.py``) and hands each scene over through
:mod:`console.preview.spool`. :mod:`console.preview.mechanism` computes what is drawn:
the full series-parallel mechanism, its loops closed at every node by ``solver.hybrid``.
"""
