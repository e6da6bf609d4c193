within WMR.Interfaces;
connector NegativePin "Negative pin of an electrical component"
  import SI = WMR.Units;
  SI.Voltage v "Potential at the pin";
  flow SI.Current i "Current flowing into the pin";
  annotation(Documentation(info="<html><p>Identical to <code>Pin</code>; marks the
negative terminal.</p></html>"));
end NegativePin;
