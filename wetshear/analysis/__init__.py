"""wetshear.analysis"""
