within WMR.Components;
model Inductor "Ideal linear electrical inductor"
  import SI = WMR.Units;
  extends WMR.Interfaces.OnePort(i(start=0));
  parameter SI.Inductance L = 1 "Inductance";
equation
  L*der(i) = v;
  annotation(Documentation(info="<html><p><code>L*der(i) = v</code>; the current
<code>i</code> is a state.</p></html>"));
end Inductor;
