"""wetshear.plots"""
