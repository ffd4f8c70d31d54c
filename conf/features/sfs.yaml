# +experiment=multiclass features=sfs: each multi-class detector's features chosen per fold by sequential
# forward selection (falldet/learn/model_selection/feature_selection.py); the binary detectors keep features.names.
selection: sfs
