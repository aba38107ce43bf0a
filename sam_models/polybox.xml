<?xml version="1.0" encoding="UTF-8"?>
<!-- The seed's Section 6.1.2 example (Figure 6.2): three multipliers and two adders.
     x = a*c, y = b*d, z = c*e, f = x + y, g = y + z. -->
<model name="polybox" format="1">
  <component name="M1" type="multiplier" in1="a" in2="c" out="x"/>
  <component name="M2" type="multiplier" in1="b" in2="d" out="y"/>
  <component name="M3" type="multiplier" in1="c" in2="e" out="z"/>
  <component name="A1" type="adder" in1="x" in2="y" out="f"/>
  <component name="A2" type="adder" in1="y" in2="z" out="g"/>
</model>
