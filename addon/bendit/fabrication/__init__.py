"""From a result's rest shape to what a wire bender needs: bend programs, drawings, summaries.

Everything here works in SI units (m, rad); millimetres and degrees appear only in the files
written (docs/fabrication.md describes the formats).
"""
