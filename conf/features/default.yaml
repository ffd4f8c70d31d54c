# The paper's seven features (eq. 4) for every detector; windows of 10 samples (falldet/learn/config.py).
selection: none
