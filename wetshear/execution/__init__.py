"""wetshear.execution"""
