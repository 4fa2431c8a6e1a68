"""The controller node that hosts any law plugin: lifecycle, inputs, hand-over, commands;
and the switch node."""
