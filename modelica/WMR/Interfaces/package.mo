within WMR;
package Interfaces "Connectors and partial models"
  annotation(Documentation(info="<html><p>Electrical and rotational connectors in the style
of the Modelica Standard Library.</p></html>"));
end Interfaces;
