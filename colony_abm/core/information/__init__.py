"""What robots know: their beliefs about n and theta, updated in compiled code, and the arrays behind them."""
