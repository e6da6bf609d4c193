"""controllers/dixon"""
