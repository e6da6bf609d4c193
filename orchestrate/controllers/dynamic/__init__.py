"""controllers/dynamic"""
