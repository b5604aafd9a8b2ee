"""(commands of this workflow are added here)"""
