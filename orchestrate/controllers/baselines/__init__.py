"""controllers/baselines"""
