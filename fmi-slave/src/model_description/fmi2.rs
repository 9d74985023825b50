//! The FMI 2.0 `modelDescription.xml` of a [`Description`].

use super::{Description, Kind};

impl Description<'_> {
    pub fn fmi2_xml(&self) -> String {
        let mut x = String::new();
        self.prologue(&mut x, "2.0", "guid", " numberOfEventIndicators=\"0\"");
        self.fmi2_co_simulation(&mut x);
        self.definitions(&mut x, "", "status fmi2");
        x.push_str("  <ModelVariables>\n");
        for (i, v) in self.variables.iter().enumerate() {
            // A choice is an Integer code here; its values are listed in the description.
            let (type_name, description) = match v.element.kind {
                Kind::Real => ("Real", v.description.clone()),
                Kind::Integer => ("Integer", v.description.clone()),
                Kind::Boolean => ("Boolean", v.description.clone()),
                Kind::Enumeration(name) => match self.enumeration(name) {
                    Some(e) => ("Integer", format!("{}; {}", v.description, e.codes())),
                    None => ("Integer", v.description.clone()),
                },
            };
            x.push_str(&format!(
                "    <!-- index {} -->\n    <ScalarVariable {}>\n      \
                 <{type_name}{}/>\n    </ScalarVariable>\n",
                i + 1,
                v.common_attributes(&description),
                v.element.attributes()
            ));
        }
        x.push_str("  </ModelVariables>\n");
        self.fmi2_model_structure(&mut x);
        x
    }

    fn fmi2_co_simulation(&self, x: &mut String) {
        x.push_str(&format!(
            "  <CoSimulation modelIdentifier=\"{}\" needsExecutionTool=\"false\" \
             canHandleVariableCommunicationStepSize=\"true\" canInterpolateInputs=\"false\" \
             maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" \
             canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" \
             providesDirectionalDerivative=\"false\"/>\n",
            self.model_identifier
        ));
    }

    fn fmi2_model_structure(&self, x: &mut String) {
        x.push_str("  <ModelStructure>\n    <Outputs>\n");
        for o in &self.outputs {
            let deps = self.dependencies(o, |k| k.to_string());
            x.push_str(&format!("      <Unknown index=\"{}\"{deps}/>\n", o.index));
        }
        x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
        // Every output is `initial="calculated"`; without a `dependencies` attribute each
        // depends on all knowns (inputs and exact parameters).
        for o in &self.outputs {
            x.push_str(&format!("      <Unknown index=\"{}\"/>\n", o.index));
        }
        x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    }
}
