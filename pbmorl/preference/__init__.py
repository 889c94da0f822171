"""Preference models: the probit GP (PBMORL), ranking SVM (RSMORL) and linear weights (WLMORL)."""
