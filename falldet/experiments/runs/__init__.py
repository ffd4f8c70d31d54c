"""The runs the jobs start: training and evaluation (binary, multi-class, tradeoff, transfer), detection on
logs, the online detector block, animation, and the log and bag exports."""
