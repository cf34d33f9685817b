"""Reports: tables, summaries and plots, built from files, never from a live simulator."""
