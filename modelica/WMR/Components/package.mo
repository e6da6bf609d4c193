within WMR;
package Components "Electrical, rotational and planar-body components"
  annotation(Documentation(info="<html><p>Components from which the plant models are
composed.</p></html>"));
end Components;
