"""Speed benchmarks of swarmgnn against reference implementations, and their result files."""
