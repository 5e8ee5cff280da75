"""SimPy owns time: the run's processes, its timeline of compiled stretches and the kernel that advances them."""
