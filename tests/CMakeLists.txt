# integration, e2e and benchmarks
