"""What a run leaves behind: recordings, spools, figures, JSON files, the viewer."""
