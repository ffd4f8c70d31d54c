"""Choosing what is fitted: the stratified fold splits, the training-lead-time search and sequential forward
feature selection."""
