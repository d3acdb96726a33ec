"""Reports: per-step traces, summary metrics, tables and figures. Import the submodules you need
(``ecodrive.report.figures`` loads matplotlib, so nothing is imported here)."""
