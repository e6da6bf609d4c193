within StiffModels;
package Units "SI unit types (subset of Modelica.Units.SI, declared locally)"
  type Time = Real(final quantity="Time", final unit="s") "Time";
  type Frequency = Real(final quantity="Frequency", final unit="Hz") "Frequency";
  type AngularFrequency = Real(final quantity="AngularFrequency", final unit="rad/s") "Angular frequency";
  type DampingCoefficient = Real(final quantity="DampingCoefficient", final unit="s-1") "Inverse of a time constant";
  type RateConstant = Real(final quantity="RateConstant", final unit="s-1") "Rate constant of a reaction in mole fractions (not in Modelica.Units.SI)";
  type Voltage = Real(final quantity="ElectricPotential", final unit="V") "Electric potential or voltage";
  type Current = Real(final quantity="ElectricCurrent", final unit="A") "Electric current";
  type Resistance = Real(final quantity="Resistance", final unit="Ohm") "Electrical resistance";
  type Conductance = Real(final quantity="Conductance", final unit="S") "Electrical conductance";
  type Capacitance = Real(final quantity="Capacitance", final unit="F", min=0) "Capacitance";
  type MoleFraction = Real(final quantity="MoleFraction", final unit="1", min=0, max=1) "Mole fraction (amount of a species over the total amount)";
  annotation(Documentation(info="<html>
<p>The SI types of the stiff test models, with the names, quantities and units of
<code>Modelica.Units.SI</code> (MSL 4.0). They are declared here because the models are
built without the Modelica Standard Library.</p>
</html>"));
end Units;
