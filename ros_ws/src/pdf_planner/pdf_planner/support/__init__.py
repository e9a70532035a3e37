"""What the nodes, the runner and the reports share of the operating system: files written
atomically, the user's cache directory, stack dumps on a signal, the progress stream."""
