"""Session reports (PDF) and exports (CSV, MCAP, the raw CAN log) from the session logs.

Data flows one way: :mod:`session_data` reads a session's log batches page by page from the
database (never the whole session at once), :mod:`tracking` and :mod:`session_facts` reduce
them to the numbers a report shows, :mod:`figures` draws them, :mod:`session_pdf` and
:mod:`progress_pdf` lay them out, :mod:`csv_export` and :mod:`mcap_export` stream them.
docs/reports.md lists what each file holds, who may read it and the memory bound.
"""
